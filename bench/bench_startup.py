"""FMU start-up: instantiate to the end of the first doStep, cold and warm JIT cache.

    .venv/bin/python bench/bench_startup.py

Each measurement in a fresh process (bench/fmu_probe.py startup). Cold: an
empty SHEARER_CACHE_DIR, so numba compiles; warm: a second process on the
same directory, which loads the compiled code. For reference: the python
backend, the no-physics FMU and the native CoalShearer (no Python, no cache).
"""
from __future__ import annotations

import statistics
import tempfile

from common import coal_shearer_fmu, fresh, native_fmu, null_fmu, show

REPEAT = 3


def main() -> dict:
    shearer, null = coal_shearer_fmu(), null_fmu()
    cold, warm = [], []
    for _ in range(REPEAT):
        with tempfile.TemporaryDirectory(prefix="shearer_jit_") as cache:
            env = {"SHEARER_CACHE_DIR": cache}
            cold.append(fresh(["startup", shearer], env))
            warm.append(fresh(["startup", shearer], env))
    python = [fresh(["startup", shearer], {"SHEARER_JIT": "0"}) for _ in range(REPEAT)]
    baseline = [fresh(["startup", null]) for _ in range(REPEAT)]
    native = [fresh(["startup", native_fmu()]) for _ in range(REPEAT)]
    key = "instantiate_to_first_step_s"
    figures = {name: statistics.median(run[key] for run in runs)
               for name, runs in (("cold_s", cold), ("warm_s", warm), ("python_s", python), ("null_s", baseline),
                             ("native_s", native))}
    figures["cold_first_step_s"] = statistics.median(run["first_step_s"] for run in cold)
    figures["warm_initialize_s"] = statistics.median(run["initialize_s"] for run in warm)
    show(f"FMU start-up: instantiate .. first doStep done, fresh process each, median of {REPEAT}", [
        ("numba, cold cache (compiles)", figures["cold_s"], "s"),
        ("  of which the first doStep (compiles advance_held)", figures["cold_first_step_s"], "s"),
        ("numba, warm cache", figures["warm_s"], "s"),
        ("  of which initialization (imports numba, loads the cache)", figures["warm_initialize_s"], "s"),
        ("python backend (SHEARER_JIT=0)", figures["python_s"], "s"),
        ("NullShearer", figures["null_s"], "s"),
        ("native CoalShearer (C)", figures["native_s"], "s"),
        ("native / NullShearer", figures["native_s"] / figures["null_s"], "x"),
    ])
    return figures


if __name__ == "__main__":
    main()
