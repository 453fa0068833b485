"""FMU speed: the paper's 30 s run at 1 ms through fmpy, CoalShearer against a no-physics FMU.

    .venv/bin/python bench/bench_fmu.py

shearer_host.run.simulate_fmu (fmpy.simulate_fmu with an input table of the
loads), each run in a fresh process (bench/fmu_probe.py), the median of 3.
NullShearer has CoalShearer's variables and does nothing in doStep: what is
left is the cost of fmpy, pythonfmu and variable access. Start-up (to the end
of the first doStep) and stepping are reported apart. The JIT cache is warmed
by an untimed run first; the python backend (SHEARER_JIT=0) for reference.
The native CoalShearer (build/native, C, no Python inside) beside them: the
same variables, so fmpy does the same work around it. Then, through
FMU2Slave directly (fmu_probe.py calls), the time of each FMI call of a step:
setReal of the loads, doStep, getReal of every output.
"""
from __future__ import annotations

import statistics

from common import coal_shearer_fmu, fresh, native_fmu, null_fmu, show

T_END, DT, REPEAT = 30.0, 1e-3, 3


def _median_run(fmu, env=None):
    runs = [fresh(["simulate", fmu, T_END, DT], env) for _ in range(REPEAT)]
    return {key: statistics.median(run[key] for run in runs)
            for key in ("seconds", "startup_s", "per_step_us")} | {"backend": runs[0]["backend"]}


def main() -> dict:
    shearer, null, native = coal_shearer_fmu(), null_fmu(), native_fmu()
    fresh(["startup", shearer])   # fill the JIT cache (if cold) outside the timings
    runs = {"null": _median_run(null), "numba": _median_run(shearer),
            "python": _median_run(shearer, {"SHEARER_JIT": "0"}), "native": _median_run(native)}
    figures = {f"{name}_{key}": value for name, run in runs.items() for key, value in run.items()}
    for name in ("numba", "python", "native"):
        figures[f"ratio_{name}_null_total"] = runs[name]["seconds"] / runs["null"]["seconds"]
        figures[f"ratio_{name}_null_stepping"] = runs[name]["per_step_us"] / runs["null"]["per_step_us"]
    rows = []
    for name, label in (("null", "NullShearer (no physics)"), ("numba", "CoalShearer, numba backend"),
                        ("python", "CoalShearer, SHEARER_JIT=0 (python)"),
                        ("native", "CoalShearer native (C, build/native)")):
        run = runs[name]
        rows += [(f"{label}: whole run", run["seconds"], "s"),
                 ("  start-up (instantiate .. first doStep done)", run["startup_s"], "s"),
                 ("  per step after the first", run["per_step_us"], "us")]
    for name, fmu, env in (("null", null, None), ("numba", shearer, None), ("python", shearer, {"SHEARER_JIT": "0"}),
                           ("native", native, None)):
        split = fresh(["calls", fmu], env)
        figures.update({f"{name}_{key}": value for key, value in split.items() if key.endswith("_us")})
        rows.append((f"  {name}: setReal (4 loads) / doStep / getReal (all outputs)", split["doStep_us"],
                     f"us doStep; {split['setReal_us']:.1f} / {split['getReal_us']:.1f} us set / get"))
    rows += [("numba / null, whole run (target <= 1.2)", figures["ratio_numba_null_total"], "x"),
             ("numba / null, per step", figures["ratio_numba_null_stepping"], "x"),
             ("python / null, whole run", figures["ratio_python_null_total"], "x"),
             ("python / null, per step", figures["ratio_python_null_stepping"], "x"),
             ("native / null, whole run", figures["ratio_native_null_total"], "x"),
             ("native / null, per step", figures["ratio_native_null_stepping"], "x"),
             ("native / numba, whole run", figures["native_seconds"] / figures["numba_seconds"], "x")]
    show(f"FMU: simulate_fmu, {T_END:g} s at {DT * 1e3:g} ms ({round(T_END / DT):,} doSteps), "
         f"fresh process each, median of {REPEAT}", rows)
    return figures


if __name__ == "__main__":
    main()
