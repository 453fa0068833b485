"""Test helpers for the co-simulation tests: build the three FMUs and the SSPs into a
folder, run engines in parallel fresh processes, compare signals."""
from __future__ import annotations

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from compare import peak_relative_error, relative_difference  # noqa: F401  (the tests' one comparison)
from shearer_host import engines, ssp
from shearer_host.jacobi import jacobi_run  # noqa: F401  (the tests' core coupling)
from shearer_host.build import FMUS, build

ROOT = Path(__file__).resolve().parent.parent
COORDINATES = ["u", "w", "theta", "phi1", "phi2"]


def build_all(dest: Path) -> dict:
    """name -> path for every FMU and the SSPs of `make ssp` (ssp.SYSTEMS and the FORCE_ONLY variants)."""
    paths = {name: build(name, dest) for name in FMUS}
    for path in ssp.build_all(dest, dest):
        paths[path.stem] = path
    return paths


def build_drum_cutting(dest: Path) -> Path:
    """ShearerWithDrumCutting.ssp with the two FMUs it packs, built fresh into dest."""
    for name in ("CoalShearer", "CuttingLoad"):
        build(name, dest)
    return ssp.write_ssp(ssp.shearer_with_drum_cutting(), dest / "ShearerWithDrumCutting.ssp", dest)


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


def coupling_error(coupled, internal) -> float:
    """Largest deviation of any coordinate, relative to its peak in the internal run
    (compare.peak_relative_error per coordinate column: fails on NaN or a zero peak)."""
    coupled, internal = np.asarray(coupled), np.asarray(internal)
    assert coupled.shape == internal.shape, (coupled.shape, internal.shape)
    return max(peak_relative_error(coupled[:, j], internal[:, j], COORDINATES[j]) for j in range(coupled.shape[1]))
