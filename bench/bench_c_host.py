"""C hosts: every output read every step, one fmi2GetReal per output against one call for all.

    .venv/bin/python bench/bench_c_host.py

A C host of our own (bench/c_host/fmu_reads.c, no Python of its own, run with
the `shearer host-env` settings) steps the paper case at 1 ms, its loads
(Eq. 8) set with one fmi2SetReal before each doStep, and reads all 34 outputs
after it: "each" makes one fmi2GetReal per output, as the FMI Compliance
Checker does; "batch" one call for all. Both CoalShearer FMUs:
build/CoalShearer.fmu (pythonfmu: every fmi2 call enters Python) and
build/native/CoalShearer.fmu (C). Figures are the host's stepping loop (after
initialization) per step, median over the rounds (2 s of the case for the
pythonfmu FMU, the whole 30 s for the native one, whose steps take a few us
and would drown in the machine's noise), the FMUs and modes taking turns;
each ratio is the quotient of the two medians shown. Then the checker's
pattern over the whole 30 s case, once per FMU (whole process: start-up too).
"""
from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

from c_host import fmu_reads
from common import coal_shearer_fmu, median_of, native_fmu, number, ratio, section_cli, show, table, verdict

T_END, ROUNDS, T_CHECKER = {"pythonfmu": 2.0, "native": 30.0}, 5, 30.0
QUICK = {"pythonfmu": 0.2, "native": 2.0}, 1, 2.0   # --quick: t_end, rounds, checker run
TARGET_RATIO = 3.0   # issue 19: per-variable reads at most 3x one read for all outputs


def per_step_us(result) -> float:
    instance = result["instances"][0]
    return instance["loop_s"] / instance["steps"] * 1e6


def main(quick=False) -> dict:
    from shearer_host.native import c_compiler

    t_end, rounds, t_checker = QUICK if quick else (T_END, ROUNDS, T_CHECKER)
    cc = c_compiler()
    if cc is None:
        print("\n== C hosts: skipped (no C compiler)")
        return {"skipped": "no C compiler"}
    fmus = {"pythonfmu": coal_shearer_fmu(), "native": native_fmu()}
    figures, rows = {"t_end_s": t_end, "rounds": rounds, "t_checker_s": t_checker}, []
    with tempfile.TemporaryDirectory(prefix="bench_c_host_") as tmp:
        host = fmu_reads.compile_host(cc, Path(tmp) / "fmu_reads")
        runs = {(key, mode): [] for key in fmus for mode in ("each", "batch")}
        for _ in range(rounds):
            for (key, mode), done in runs.items():
                done.append(per_step_us(fmu_reads.run(host, fmus[key], mode, t_end[key])))
        for key in fmus:
            each, batch = (statistics.median(runs[key, mode]) for mode in ("each", "batch"))
            figures.update({f"{key}_each_us": each, f"{key}_batch_us": batch, f"{key}_ratio": each / batch,
                            f"{key}_ratios": [e / b for e, b in zip(runs[key, "each"], runs[key, "batch"])]})
            rows += [(f"{key}: one fmi2GetReal per output, per step", each, "µs"),
                     (f"{key}: one fmi2GetReal for all outputs, per step", batch, "µs"),
                     (f"  {key}: per-output / batched (target <= {TARGET_RATIO:g})", each / batch, "x")]
        for key, fmu in fmus.items():
            start = time.perf_counter()
            result = fmu_reads.run(host, fmu, "each", t_checker)
            figures[f"{key}_checker_30s_s"] = seconds = time.perf_counter() - start
            figures[f"{key}_checker_30s_loop_s"] = result["instances"][0]["loop_s"]
            rows.append((f"{key}: the 30 s case, every output every step, one call each (whole process)",
                         seconds, f"s (of which stepping {result['instances'][0]['loop_s']:.2f} s)"))
    show(f"C host (bench/c_host/fmu_reads.c, host-env settings): paper case at 1 ms, 34 outputs read "
         f"every step, median of {rounds} runs of " + ", ".join(f"{t:g} s ({k})" for k, t in t_end.items()), rows)
    return figures


def markdown(f) -> str:
    """The section's table and target, from main's figures."""
    if "skipped" in f:
        return f"Skipped: {f['skipped']}.\n"
    rows = [(f"CoalShearer, {key}", f"{number(f[f'{key}_each_us'])} µs", f"{number(f[f'{key}_batch_us'])} µs",
             ratio(f[f"{key}_each_us"], f[f"{key}_batch_us"], "µs"),
             f"{number(f[f'{key}_checker_30s_s'])} s (stepping {number(f[f'{key}_checker_30s_loop_s'])} s)")
            for key in ("pythonfmu", "native")]
    spans = ", ".join(f"{t:g} s ({k})" for k, t in f["t_end_s"].items())
    return (f"Per step, the host's stepping loop after initialization, median of {f['rounds']} run(s) of {spans}, "
            f"the FMUs and modes taking turns; then the checker's pattern over {f['t_checker_s']:g} s, whole "
            "process (start-up included), once per FMU.\n\n"
            + table(("FMU", "one call per output", "one call for all", "per output / all",
                     f"{f['t_checker_s']:g} s case, one call per output"), rows)
            + f"\n\nTarget (issue 19): per-output reads <= {TARGET_RATIO:g} x one call for all, pythonfmu FMU: "
              f"**{verdict(statistics.median(f['pythonfmu_ratios']), TARGET_RATIO)}** (per-round ratios: {median_of(f['pythonfmu_ratios'])}).\n")


if __name__ == "__main__":
    raise SystemExit(section_cli(__doc__, "c_host", main, markdown))
