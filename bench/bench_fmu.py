"""FMU speed: the paper's 30 s run at 1 ms through fmpy, CoalShearer against a no-physics FMU.

    .venv/bin/python bench/bench_fmu.py [--quick] [--out DIR]

shearer_host.run.simulate_fmu (fmpy.simulate_fmu with an input table of the
loads), each run in a fresh process (bench/fmu_probe.py), the variants taking
turns for 9 rounds: figures are medians, ratios the median over the rounds of
the ratio within a round (and of the best runs, beside it).
NullShearer has CoalShearer's variables, the same glue (the same variable
access through the value-reference table) and does nothing in doStep: what
is left is the cost of fmpy, pythonfmu and variable access. Start-up (to the
end of the first doStep) and stepping are reported apart. CoalShearer runs
its compiled C doStep by default; the numba and python fallbacks
(SHEARER_FMU_BACKEND) for reference, numba's JIT cache warmed by an untimed
run first. Then, through FMU2Slave directly: one doStep split into host
(fmpy's wrapper), pythonfmu (its C++ layer and the call into Python) and
ours (the slave's do_step), and the time of setReal of the loads and getReal
of every output. The native CoalShearer (build/native, C, no Python inside)
beside them: the same variables, so fmpy does the same work around it (its
doStep has no pythonfmu part: all of it after fmpy's wrapper is "ours").
--quick: 2 rounds of 3 s runs, short split loops (checks the machinery only).
"""
from __future__ import annotations

import statistics

from common import fresh, median_of, native_variants, number, pythonfmu_variants, ratio, section_cli, show, table, verdict

T_END, DT, REPEAT = 30.0, 1e-3, 9
TARGET_TOTAL, TARGET_STEP = 1.2, 1.1   # issue 12: whole run and per step vs the no-physics FMU


def _runs(variants, repeat, t_end) -> tuple:
    """(key -> medians of `repeat` whole runs, key -> the runs). The variants take
    turns (A B A B ...), so that each round's runs meet the same load on this shared
    machine and ratios can be taken within a round."""
    runs = {key: [] for key, *_ in variants}
    for _ in range(repeat):
        for key, _label, fmu, env in variants:
            runs[key].append(fresh(["simulate", fmu, t_end, DT], env))
    names = ("seconds", "startup_s", "per_step_us")
    medians = {key: {name: statistics.median(run[name] for run in done) for name in names}
               | {"best_" + name: min(run[name] for run in done) for name in names}
               | {"backend": done[0]["backend"]} for key, done in runs.items()}
    return medians, runs


def measure(variants, quick=False) -> tuple:
    """(figures, rows, runs) of whole runs, per-step costs and the doStep split of each variant."""
    for key, _label, fmu, env in variants:
        if key == "numba":
            fresh(["startup", fmu], env)   # fill the JIT cache (if cold) outside the timings
    repeat, t_end = (2, 3.0) if quick else (REPEAT, T_END)
    runs, rounds = _runs(variants, repeat, t_end)
    figures, rows = {"rounds": rounds, "repeat": repeat, "t_end": t_end,
                     "labels": {key: label for key, label, *_ in variants}}, []
    for key, label, fmu, env in variants:
        run = runs[key]
        loops = (500 if key == "python" else 2_000) if quick else (5_000 if key == "python" else 20_000)
        split = fresh(["split", fmu, loops], env)
        calls = fresh(["calls", fmu, loops], env)
        figures.update({f"{key}_{name}": value for name, value in run.items()})
        figures.update({f"{key}_split_{name}": value for name, value in split.items() if name.endswith("_us")})
        figures.update({f"{key}_{name}": value for name, value in calls.items() if name.endswith("_us")})
        rows += [(f"{label} [{run['backend'] or '-'}]: whole run", run["seconds"], "s"),
                 ("  start-up (instantiate .. first doStep done)", run["startup_s"], "s"),
                 ("  per step after the first", run["per_step_us"], "us"),
                 ("  doStep: host (fmpy) + pythonfmu + ours", split["doStep_us"],
                  f"us = {split['host_us']:.2f} + {split['pythonfmu_us'] or 0.0:.2f} + {split['ours_us']:.2f}"),
                 ("  setReal (4 loads) / getReal (all outputs)", calls["setReal_us"],
                  f"us / {calls['getReal_us']:.2f} us")]
    return figures, rows, (runs, rounds)


def ratios(figures, measured, baseline="null") -> list:
    """Whole-run and per-step ratios of every variant to the baseline: the median over
    the rounds of the ratio within a round (robust to the load drifting between rounds),
    with the ratio of the best runs beside it; added to figures."""
    runs, rounds = measured
    rows = []
    for key in runs:
        if key == baseline:
            continue
        paired = lambda name: statistics.median(a[name] / b[name] for a, b in zip(rounds[key], rounds[baseline]))
        best = lambda name: runs[key]["best_" + name] / runs[baseline]["best_" + name]
        total = figures[f"ratio_{key}_null_total"] = paired("seconds")
        step = figures[f"ratio_{key}_null_stepping"] = paired("per_step_us")
        figures[f"ratio_{key}_null_total_best"] = best("seconds")
        figures[f"ratio_{key}_null_stepping_best"] = best("per_step_us")
        targets = (f" (target <= {TARGET_TOTAL})", f" (target <= {TARGET_STEP})") if key == "c" else ("", "")
        rows += [(f"{key} / null, whole run{targets[0]}", total, f"x (best runs: {best('seconds'):.3f} x)"),
                 (f"{key} / null, per step{targets[1]}", step, f"x (best runs: {best('per_step_us'):.3f} x)")]
    return rows


def main(quick=False) -> dict:
    figures, rows, measured = measure(pythonfmu_variants() + native_variants(), quick)
    rows += ratios(figures, measured)
    show(f"FMU: simulate_fmu, {figures['t_end']:g} s at {DT * 1e3:g} ms ({round(figures['t_end'] / DT):,} doSteps), "
         f"fresh process each, medians of {figures['repeat']} rounds taking turns", rows)
    return figures


def markdown(f, baseline="null") -> str:
    """The section's tables and targets, from main's figures."""
    keys = list(f["labels"])
    rows = [(f["labels"][k], number(f[f"{k}_seconds"]) + " s", number(f[f"{k}_startup_s"]) + " s",
             number(f[f"{k}_per_step_us"]) + " us",
             f"{f[f'{k}_split_doStep_us']:.2f} us = {f[f'{k}_split_host_us']:.2f} + "
             f"{f[f'{k}_split_pythonfmu_us'] or 0.0:.2f} + {f[f'{k}_split_ours_us']:.2f}",
             f"{f[f'{k}_setReal_us']:.1f} / {f[f'{k}_getReal_us']:.1f} us") for k in keys]
    text = (f"The paper's {f['t_end']:g} s run at {DT * 1e3:g} ms, fresh process each, {f['repeat']} rounds "
            "taking turns, medians.\n\n"
            + table(("FMU", "whole run", "start-up (to the end of the 1st doStep)", "per step after",
                     "doStep = host + pythonfmu + ours", "setReal (4) / getReal (all outputs)"), rows))
    rounds, base = f["rounds"], f["rounds"][baseline]
    paired = lambda k, name: [a[name] / b[name] for a, b in zip(rounds[k], base)]
    ratio_rows = [(f"{k} / {baseline}", ratio(f[f"{k}_seconds"], f[f"{baseline}_seconds"], "s"),
                   median_of(paired(k, "seconds")),
                   ratio(f[f"{k}_per_step_us"], f[f"{baseline}_per_step_us"], "us"),
                   median_of(paired(k, "per_step_us"))) for k in keys if k != baseline]
    text += ("\n\nRatios to NullShearer: of the medians above, and the median of the rounds' own ratios "
             "(each round's runs met the same load; the targets are judged on these).\n\n"
             + table(("", "whole run, medians", "whole run, rounds", "per step, medians", "per step, rounds"),
                     ratio_rows) + "\n")
    if "c" in keys:
        total, step = paired("c", "seconds"), paired("c", "per_step_us")
        text += (f"\nTargets (issue 12), the compiled C CoalShearer against NullShearer, on the rounds' ratios: "
                 f"whole run <= {TARGET_TOTAL:g}: **{verdict(statistics.median(total), TARGET_TOTAL)}** "
                 f"({median_of(total)}); per step <= {TARGET_STEP:g}: "
                 f"**{verdict(statistics.median(step), TARGET_STEP)}** ({median_of(step)}).\n")
    return text


if __name__ == "__main__":
    raise SystemExit(section_cli(__doc__, "fmu", main, markdown))
