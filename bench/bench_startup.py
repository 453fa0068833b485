"""FMU start-up: instantiate to the end of the first doStep, cold and warm, against the no-physics FMU.

    .venv/bin/python bench/bench_startup.py [--quick] [--out DIR]

Each measurement in a fresh process (bench/fmu_probe.py startup). Cold: an
empty per-user cache (SHEARER_CACHE_DIR a new directory), so numba, if it
runs, compiles; warm: a second process on the same directory. The FMU's
files are extracted anew by every process. CoalShearer runs its compiled C
doStep by default; the numba and python fallbacks (SHEARER_FMU_BACKEND) for
reference. The variants take turns; ratios are the median over the rounds of
the ratio within a round. --quick: one round.
"""
from __future__ import annotations

import statistics
import tempfile

from common import fresh, median_of, native_variants, number, pythonfmu_variants, ratio, section_cli, show, table, verdict

REPEAT = 3
TARGET_COLD = 3.0   # issue 12: cold start <= 3 x the no-physics FMU
KEY = "instantiate_to_first_step_s"


def cold_and_warm(variants, repeat=REPEAT) -> dict:
    """key -> medians over `repeat` of a cold start (empty cache) and a warm one after it;
    the variants take turns, so that the machine's load falls on all alike."""
    cold, warm = ({key: [] for key, *_ in variants} for _ in range(2))
    for _ in range(repeat):
        for key, _label, fmu, env in variants:
            with tempfile.TemporaryDirectory(prefix="shearer_cache_") as cache:
                cold[key].append(fresh(["startup", fmu], env | {"SHEARER_CACHE_DIR": cache}))
                warm[key].append(fresh(["startup", fmu], env | {"SHEARER_CACHE_DIR": cache}))
    median = lambda runs, name: statistics.median(run[name] for run in runs)
    base = variants[0][0]
    paired = lambda runs, key: [a[KEY] / b[KEY] for a, b in zip(runs[key], runs[base])]
    return {key: {"cold_s": median(cold[key], KEY), "warm_s": median(warm[key], KEY),
                  "cold_first_step_s": median(cold[key], "first_step_s"),
                  "cold_instantiate_s": median(cold[key], "instantiate_s"), "backend": cold[key][0]["backend"],
                  "cold_ratio": statistics.median(paired(cold, key)), "warm_ratio": statistics.median(paired(warm, key)),
                  "cold_ratios": paired(cold, key), "warm_ratios": paired(warm, key)}
            for key in cold}


def main(quick=False) -> dict:
    figures, rows, baseline = {}, [], None
    variants = pythonfmu_variants() + native_variants()
    repeat = 1 if quick else REPEAT
    runs = cold_and_warm(variants, repeat)
    figures["repeat"], figures["labels"] = repeat, {key: label for key, label, *_ in variants}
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
    show(f"FMU start-up: instantiate .. first doStep done, fresh process each, median of {repeat}", rows)
    return figures


def markdown(f, baseline="null") -> str:
    """The section's table and target, from main's figures."""
    rows = []
    for key, label in f["labels"].items():
        cold, warm = f[f"{key}_cold_s"], f[f"{key}_warm_s"]
        first = f"{number(cold)} s (first doStep {number(f[f'{key}_cold_first_step_s'])} s)"
        if key == baseline:
            rows.append((label, first, f"{number(warm)} s", "1", "1", "1"))
            continue
        rows.append((label, first, f"{number(warm)} s", ratio(cold, f[f"{baseline}_cold_s"], "s"),
                     ratio(warm, f[f"{baseline}_warm_s"], "s"), median_of(f[f"{key}_cold_ratios"])))
    text = (f"Instantiate to the end of the first doStep, fresh process each, {f['repeat']} round(s) taking turns, "
            "medians; cold: an empty per-user cache (`SHEARER_CACHE_DIR` a new directory), warm: a second process "
            "on it.\n\n" + table(("FMU", "cold", "warm", "cold / null, medians", "warm / null, medians",
                                  "cold / null, rounds"), rows) + "\n")
    if "c_cold_ratios" in f:
        text += (f"\nTarget (issue 12): the compiled C CoalShearer's cold start <= {TARGET_COLD:g} x NullShearer's, "
                 f"on the rounds' ratios: **{verdict(f['c_cold_ratio'], TARGET_COLD)}** ({median_of(f['c_cold_ratios'])}).\n")
    return text


if __name__ == "__main__":
    raise SystemExit(section_cli(__doc__, "startup", main, markdown))
