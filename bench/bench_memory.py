"""FMU memory: peak RSS of 10^6 doSteps against 10^4, driving FMU2Slave directly.

    .venv/bin/python bench/bench_memory.py [--steps N] [--quick] [--out DIR]

fmpy.simulate_fmu stores every output row, which would dominate; here the
probe sets the loads and reads three outputs at every step and keeps nothing
(bench/fmu_probe.py memory), each run in a fresh process. Flat means no
per-step allocation survives a step. --quick: 10^5 steps for the long run.
"""
from __future__ import annotations

from common import coal_shearer_fmu, fresh, number, section_cli, show, table


def main(steps=1_000_000, quick=False) -> dict:
    long_steps = min(steps, 100_000) if quick else steps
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


def markdown(f) -> str:
    """The section's table, from main's figures."""
    after = ", ".join(f"{number(point['rss_kb'] / 1024)} MB after {int(steps):,}" for steps, point in
                      sorted(f["long_checkpoints"].items(), key=lambda item: int(item[0])))
    rows = [(f"{f['short_steps']:,}", number(f["short_peak_rss_mb"]) + " MB", ""),
            (f"{f['long_steps']:,}", number(f["long_peak_rss_mb"]) + " MB", after)]
    return (f"Peak RSS of CoalShearer ({f['backend']} doStep), FMU2Slave driven directly (loads set, 3 outputs "
            "read, nothing stored), fresh process each.\n\n" + table(("steps", "peak RSS", "RSS during the run"), rows)
            + f"\n\nGrowth from {f['short_steps']:,} to {f['long_steps']:,} steps: {f['growth_mb']:.1f} MB.\n")


if __name__ == "__main__":
    raise SystemExit(section_cli(__doc__, "memory", main, markdown, extra=lambda parser: parser.add_argument(
        "--steps", type=int, default=1_000_000, help="doSteps of the long run (default 10^6)")))
