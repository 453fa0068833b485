"""FMU start-up: instantiate to the end of the first doStep, cold and warm, against the no-physics FMU.

    .venv/bin/python bench/bench_startup.py

Each measurement in a fresh process (bench/fmu_probe.py startup). Cold: an
empty per-user cache (SHEARER_CACHE_DIR a new directory), so numba, if it
runs, compiles; warm: a second process on the same directory. The FMU's
files are extracted anew by every process. CoalShearer runs its compiled C
doStep by default; the numba and python fallbacks (SHEARER_FMU_BACKEND) for
reference. The variants take turns; ratios are the median over the rounds of
the ratio within a round.
"""
from __future__ import annotations

import statistics
import tempfile

from common import fresh, native_variants, pythonfmu_variants, show

REPEAT = 3
TARGET_COLD = 3.0   # issue 12: cold start <= 3 x the no-physics FMU
KEY = "instantiate_to_first_step_s"


def cold_and_warm(variants) -> dict:
    """key -> medians over REPEAT of a cold start (empty cache) and a warm one after it;
    the variants take turns, so that the machine's load falls on all alike."""
    cold, warm = ({key: [] for key, *_ in variants} for _ in range(2))
    for _ in range(REPEAT):
        for key, _label, fmu, env in variants:
            with tempfile.TemporaryDirectory(prefix="shearer_cache_") as cache:
                cold[key].append(fresh(["startup", fmu], env | {"SHEARER_CACHE_DIR": cache}))
                warm[key].append(fresh(["startup", fmu], env | {"SHEARER_CACHE_DIR": cache}))
    median = lambda runs, name: statistics.median(run[name] for run in runs)
    base = variants[0][0]
    paired = lambda runs, key: statistics.median(a[KEY] / b[KEY] for a, b in zip(runs[key], runs[base]))
    return {key: {"cold_s": median(cold[key], KEY), "warm_s": median(warm[key], KEY),
                  "cold_first_step_s": median(cold[key], "first_step_s"),
                  "cold_instantiate_s": median(cold[key], "instantiate_s"), "backend": cold[key][0]["backend"],
                  "cold_ratio": paired(cold, key), "warm_ratio": paired(warm, key)}
            for key in cold}


def main() -> dict:
    figures, rows, baseline = {}, [], None
    variants = pythonfmu_variants() + native_variants()
    runs = cold_and_warm(variants)
    for key, label, _fmu, _env in variants:
        run = runs[key]
        figures.update({f"{key}_{name}": value for name, value in run.items()})
        baseline = baseline or run
        rows += [(f"{label} [{run['backend'] or '-'}]: cold", run["cold_s"], "s"),
                 ("  of which instantiation / the first doStep", run["cold_instantiate_s"],
                  f"s / {run['cold_first_step_s']:.4f} s"),
                 ("  warm", run["warm_s"], "s")]
        if run is not baseline:
            cold = figures[f"ratio_{key}_null_cold"] = run["cold_ratio"]   # within each round, median
            warm = figures[f"ratio_{key}_null_warm"] = run["warm_ratio"]
            target = f" (target <= {TARGET_COLD:g})" if key == "c" else ""
            rows += [(f"  {key} / null, cold{target}", cold, "x"), (f"  {key} / null, warm", warm, "x")]
    show(f"FMU start-up: instantiate .. first doStep done, fresh process each, median of {REPEAT}", rows)
    return figures


if __name__ == "__main__":
    main()
