"""FMU memory: peak RSS of 10^6 doSteps against 10^4, driving FMU2Slave directly.

    .venv/bin/python bench/bench_memory.py [--steps N]

fmpy.simulate_fmu stores every output row, which would dominate; here the
probe sets the loads and reads three outputs at every step and keeps nothing
(bench/fmu_probe.py memory), each run in a fresh process. Flat means no
per-step allocation survives a step.
"""
from __future__ import annotations

import sys

from common import coal_shearer_fmu, fresh, show


def main(long_steps=1_000_000) -> dict:
    shearer = coal_shearer_fmu()
    short, long = fresh(["memory", shearer, 10_000]), fresh(["memory", shearer, long_steps])
    figures = {"short_steps": 10_000, "long_steps": long_steps,
               "short_peak_rss_mb": short["peak_rss_kb"] / 1024, "long_peak_rss_mb": long["peak_rss_kb"] / 1024,
               "long_checkpoints": long["checkpoints"], "backend": long["backend"]}
    figures["growth_mb"] = figures["long_peak_rss_mb"] - figures["short_peak_rss_mb"]
    rows = [(f"peak RSS, {10_000:,} steps", figures["short_peak_rss_mb"], "MB"),
            (f"peak RSS, {long_steps:,} steps", figures["long_peak_rss_mb"], "MB"),
            ("difference", figures["growth_mb"], "MB")]
    for steps, point in sorted(long["checkpoints"].items(), key=lambda item: int(item[0])):
        rows.append((f"  long run: RSS after {int(steps):,} steps", point["rss_kb"] / 1024, "MB"))
    show(f"FMU memory ({figures['backend']} backend), fresh process each", rows)
    return figures


if __name__ == "__main__":
    steps = int(sys.argv[sys.argv.index("--steps") + 1]) if "--steps" in sys.argv else 1_000_000
    main(steps)
