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
from common import coal_shearer_fmu, native_fmu, show

T_END, ROUNDS, T_CHECKER = {"pythonfmu": 2.0, "native": 30.0}, 5, 30.0
TARGET_RATIO = 3.0   # issue 19: per-variable reads at most 3x one read for all outputs


def per_step_us(result) -> float:
    instance = result["instances"][0]
    return instance["loop_s"] / instance["steps"] * 1e6


def main() -> dict:
    from shearer_host.native import c_compiler

    cc = c_compiler()
    if cc is None:
        print("\n== C hosts: skipped (no C compiler)")
        return {"skipped": "no C compiler"}
    fmus = {"pythonfmu": coal_shearer_fmu(), "native": native_fmu()}
    figures, rows = {"t_end_s": T_END, "rounds": ROUNDS}, []
    with tempfile.TemporaryDirectory(prefix="bench_c_host_") as tmp:
        host = fmu_reads.compile_host(cc, Path(tmp) / "fmu_reads")
        runs = {(key, mode): [] for key in fmus for mode in ("each", "batch")}
        for _ in range(ROUNDS):
            for (key, mode), done in runs.items():
                done.append(per_step_us(fmu_reads.run(host, fmus[key], mode, T_END[key])))
        for key in fmus:
            each, batch = (statistics.median(runs[key, mode]) for mode in ("each", "batch"))
            figures.update({f"{key}_each_us": each, f"{key}_batch_us": batch, f"{key}_ratio": each / batch})
            rows += [(f"{key}: one fmi2GetReal per output, per step", each, "µs"),
                     (f"{key}: one fmi2GetReal for all outputs, per step", batch, "µs"),
                     (f"  {key}: per-output / batched (target <= {TARGET_RATIO:g})", each / batch, "x")]
        for key, fmu in fmus.items():
            start = time.perf_counter()
            result = fmu_reads.run(host, fmu, "each", T_CHECKER)
            figures[f"{key}_checker_30s_s"] = seconds = time.perf_counter() - start
            figures[f"{key}_checker_30s_loop_s"] = result["instances"][0]["loop_s"]
            rows.append((f"{key}: the 30 s case, every output every step, one call each (whole process)",
                         seconds, f"s (of which stepping {result['instances'][0]['loop_s']:.2f} s)"))
    show(f"C host (bench/c_host/fmu_reads.c, host-env settings): paper case at 1 ms, 34 outputs read "
         f"every step, median of {ROUNDS} runs of " + ", ".join(f"{t:g} s ({k})" for k, t in T_END.items()), rows)
    return figures


if __name__ == "__main__":
    if {"-h", "--help"} & set(sys.argv[1:]):
        print(__doc__)
    else:
        main()
