"""What the kernel's own sin and cos cost: the same kernels with the platform's sin/cos instead.

    .venv/bin/python bench/bench_libm.py

Each pair runs alternated in one process, best of 7 (so the machine's load moves both alike):
- C doStep: shearer_do_step of the committed _dostep.c against the same file with its calls
  to shearer_sincos (and any shearer_sin/shearer_cos) turned into libm's sin/cos
  (common.platform_libm); 100 RK4 substeps per call;
- numba: accelerations_into compiled as shearer_core.backend compiles it, with shearer_sincos,
  shearer_sin and shearer_cos bound to the compiled own functions or to math.sin / math.cos;
- python: the same on lists.
The platform variants exist only here, for the comparison: the kernels never call libm's sin.
"""
from __future__ import annotations

import math
import tempfile
import time
import types
from pathlib import Path

import numpy as np

from common import number, platform_libm, ratio, section_cli, show, table

SUBSTEPS, CALLS = 100, 300


def _alternated(runs: dict, repeat=7) -> dict:
    """{name: smallest time of run() over repeat rounds, the runs alternated}."""
    best = dict.fromkeys(runs, float("inf"))
    for _ in range(repeat):
        for name, run in runs.items():
            start = time.perf_counter()
            run()
            best[name] = min(best[name], time.perf_counter() - start)
    return best


def _c_runs():
    from shearer_core import HarmonicLoads, ShearerParams, compiled, dostep

    source = compiled.SOURCE.read_text()
    platform = platform_libm(source)
    folder = Path(tempfile.mkdtemp(prefix="shearer_libm_"))
    runs = {}
    for name, text in (("own", source), ("platform", platform)):
        c_file = folder / f"{name}.c"
        c_file.write_text(text)
        engine = compiled.load(compiled.compile_shared(c_file, folder / f"{name}.so", include=[compiled.SOURCE.parent]))
        x, out, work, where = engine.vector([0.0] * 10), engine.zeros(dostep.N_OUTPUTS), engine.work(), engine.index()
        inputs = engine.vector(list(HarmonicLoads()(0.0)) + [0.0] * (dostep.N_INPUTS - dostep.N_LOADS))
        step = engine.bind(x, inputs, engine.zeros(dostep.N_DERIVATIVES), engine.params(ShearerParams().as_tuple()),
                           False, out, work, where)
        runs[name] = lambda step=step: [step(1e-3, SUBSTEPS) for _ in range(CALLS)]
    return runs


def _platform_sincos(x):
    return math.sin(x), math.cos(x)


def _states(n=2000):
    rng = np.random.default_rng(0)
    return rng.normal(0.0, 0.01, (n, 5)), rng.normal(0.0, 0.1, (n, 5))


def _numba_runs():
    import numba

    from shearer_core import ShearerParams, _kernel, backend

    own = backend.get("numba").libm
    jit = numba.njit(nogil=True)
    x = np.hstack(_states())
    f, port, p, out = np.full(4, 800.0), np.zeros(len(_kernel.PORT)), np.array(ShearerParams().as_tuple()), np.zeros(5)

    def loop(x, f, port, p, out):
        for i in range(x.shape[0]):
            accelerations(x[i], f, port, p, out)

    runs = {}
    platform = {"shearer_sin": math.sin, "shearer_cos": math.cos, "shearer_sincos": jit(_platform_sincos)}
    for name, functions in (("own", own), ("platform", platform)):
        accelerations = backend._rebound(jit, _kernel.accelerations_into, **{
            f: functions[f] for f in ("shearer_sin", "shearer_cos", "shearer_sincos")})
        compiled_loop = backend._rebound(jit, loop, accelerations=accelerations)
        compiled_loop(x, f, port, p, out)     # compile
        runs[name] = lambda run=compiled_loop: [run(x, f, port, p, out) for _ in range(20)]
    return runs, 20 * x.shape[0]


def _python_runs():
    from shearer_core import ShearerParams, _kernel

    states = np.hstack(_states(500)).tolist()
    f, port, p, out = [800.0] * 4, [0.0] * len(_kernel.PORT), ShearerParams().as_tuple(), [0.0] * 5
    platform = types.FunctionType(_kernel.accelerations_into.__code__,
                                  dict(_kernel.__dict__, shearer_sin=math.sin, shearer_cos=math.cos,
                                       shearer_sincos=_platform_sincos))
    runs = {}
    for name, function in (("own", _kernel.accelerations_into), ("platform", platform)):
        runs[name] = lambda function=function: [function(x, f, port, p, out) for x in states]
    return runs, len(states)


def main(quick=False) -> dict:
    import importlib.util

    repeat = 1 if quick else 7
    figures, rows = {"repeat": repeat}, []
    c = _alternated(_c_runs(), repeat)
    for name in c:
        figures[f"c_dostep_{name}_ns"] = c[name] / (CALLS * SUBSTEPS) * 1e9
    figures["ratio_c_dostep_own_platform"] = c["own"] / c["platform"]
    rows += [("C doStep, own sin/cos", figures["c_dostep_own_ns"], "ns/RK4 substep"),
             ("C doStep, libm's sin/cos", figures["c_dostep_platform_ns"], "ns/RK4 substep"),
             ("C doStep: own / libm", figures["ratio_c_dostep_own_platform"], "x")]
    if importlib.util.find_spec("numba"):
        runs, calls = _numba_runs()
        t = _alternated(runs, repeat)
        for name in t:
            figures[f"numba_accelerations_{name}_ns"] = t[name] / calls * 1e9
        figures["ratio_numba_own_platform"] = t["own"] / t["platform"]
        rows += [("numba accelerations_into, own sin/cos", figures["numba_accelerations_own_ns"], "ns/call"),
                 ("numba accelerations_into, math.sin/cos", figures["numba_accelerations_platform_ns"], "ns/call"),
                 ("numba: own / math", figures["ratio_numba_own_platform"], "x")]
    runs, calls = _python_runs()
    t = _alternated(runs, repeat=min(repeat, 3))
    for name in t:
        figures[f"python_accelerations_{name}_ns"] = t[name] / calls * 1e9
    figures["ratio_python_own_platform"] = t["own"] / t["platform"]
    rows += [("python accelerations_into, own sin/cos", figures["python_accelerations_own_ns"], "ns/call"),
             ("python accelerations_into, math.sin/cos", figures["python_accelerations_platform_ns"], "ns/call"),
             ("python: own / math", figures["ratio_python_own_platform"], "x")]
    show(f"libm: the kernel's own sin/cos against the platform's (alternated, best of {repeat}; "
         f"python {min(repeat, 3)})", rows)
    return figures


def markdown(f) -> str:
    """The section's table, from main's figures."""
    rows = [("C doStep (`shearer_do_step`, 100 substeps per call)", "c_dostep", "ns/substep"),
            ("numba `accelerations_into`", "numba_accelerations", "ns/call"),
            ("python `accelerations_into`", "python_accelerations", "ns/call")]
    cells = [(label, f"{number(f[f'{key}_own_ns'])} {unit}", f"{number(f[f'{key}_platform_ns'])} {unit}",
              ratio(f[f"{key}_own_ns"], f[f"{key}_platform_ns"], unit.split("/")[0]))
             for label, key, unit in rows if f"{key}_own_ns" in f]
    return (f"Each kernel against the same kernel with the platform's sin/cos bound in, alternated in one "
            f"process, best of {f['repeat']} (python {min(f['repeat'], 3)}).\n\n"
            + table(("kernel", "own sin/cos", "platform sin/cos", "own / platform"), cells) + "\n")


if __name__ == "__main__":
    raise SystemExit(section_cli(__doc__, "libm", main, markdown))
