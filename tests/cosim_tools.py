"""Test helpers for the co-simulation tests: build the three FMUs and the SSPs into a
folder, run engines in parallel fresh processes, compare signals."""
from __future__ import annotations

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from shearer_core import HarmonicLoads, ShearerParams
from shearer_core.hydraulics import CylinderStepper, SpringDamper
from shearer_core.stepper import HeldInputStepper
from shearer_host import engines, ssp
from shearer_host.build import FMUS, build

ROOT = Path(__file__).resolve().parent.parent
COORDINATES = ["u", "w", "theta", "phi1", "phi2"]


def build_all(dest: Path) -> dict:
    """name -> path for every FMU, both SSPs and ShearerWithHydraulicsMode1.ssp (mode 1 cylinders)."""
    paths = {name: build(name, dest) for name in FMUS}
    for path in ssp.build_all(dest, dest):
        paths[path.stem] = path
    paths["ShearerWithHydraulicsMode1"] = ssp.write_ssp(
        ssp.shearer_with_hydraulics(pressure_dynamics=False), dest / "ShearerWithHydraulicsMode1.ssp", dest)
    return paths


def fmpy_input_run(fmu, loads_code, t_end, dt):
    """shearer_host.run.simulate_fmu(ShearerParams(), <loads_code>, t_end, dt) in a fresh
    process: the CoalShearer fed the loads as an fmpy input table."""
    code = ("import json, sys\nfrom shearer_core import ShearerParams, HarmonicLoads, TraceLoads\n"
            "from shearer_host.run import simulate_fmu\n"
            f"r = simulate_fmu(ShearerParams(), {loads_code}, {t_end!r}, {dt!r}, fmu={str(fmu)!r})\n"
            "sys.stdout.write('\\n@@' + json.dumps({k: v.tolist() for k, v in r.items()}))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, cwd=ROOT)
    if done.returncode != 0:
        raise RuntimeError(f"simulate_fmu failed ({done.returncode}):\n{done.stderr[-4000:]}")
    return json.loads(done.stdout.rsplit("\n@@", 1)[1])


def run_parallel(jobs: dict, workers=2) -> dict:
    """jobs: key -> (runner, args, kwargs), runner an engines.RUNNERS name (run in its own
    process) or a callable."""
    def call(runner, args, kwargs):
        return runner(*args, **kwargs) if callable(runner) else engines.run_isolated(runner, *args, **kwargs)

    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = {key: pool.submit(call, *job) for key, job in jobs.items()}
        return {key: future.result() for key, future in futures.items()}


def relative_difference(a: dict, b: dict, names) -> float:
    """Largest |a - b| over the common rows, relative to each signal's peak in b."""
    worst = 0.0
    for name in names:
        x, y = np.asarray(a[name]), np.asarray(b[name])
        worst = max(worst, float(np.max(np.abs(x - y)) / np.max(np.abs(y))))
    return worst


def jacobi_run(H, t_end, law=None):
    """shearer_core alone, the way the hydraulic SSP couples it: the shearer steps with the
    paper's loads at t_k held and, unless law is None (internal k3, c3, k4, c4), with
    external hydraulics fed by two CylinderStepper(law) that step with the shearer's
    outputs at t_k. Returns the coordinates at t_0..t_n (n+1, 5)."""
    params, loads = ShearerParams(), HarmonicLoads()
    shearer = HeldInputStepper(params, None, H, external_hydraulics=law is not None, backend="python")
    names = list(shearer.output_dict())
    index = [names.index(n) for n in ("s3", "s3_dot", "s4", "s4_dot")]
    left, right = (CylinderStepper(law or SpringDamper(), max_step=1e-3) for _ in range(2))
    q = [shearer.x[:5]]
    for k in range(round(t_end / H)):
        s3, s3_dot, s4, s4_dot = (shearer.outputs[i] for i in index)
        shearer.step(k * H, H, loads(k * H), (left.F_cyl, right.F_cyl))
        left.step(k * H, H, s3, s3_dot)
        right.step(k * H, H, s4, s4_dot)
        q.append(shearer.x[:5])
    return np.array(q)


def coupling_error(coupled, internal) -> float:
    """Largest deviation of any coordinate, relative to its peak in the internal run."""
    coupled, internal = np.asarray(coupled), np.asarray(internal)
    return float(np.max(np.max(np.abs(coupled - internal), axis=0) / np.max(np.abs(internal), axis=0)))
