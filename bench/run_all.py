"""Run every benchmark section and save the figures.

    .venv/bin/python bench/run_all.py [--out DIR] [SECTION ...]

Sections: core, libm, fmu, scipy, startup, memory, dask (default: all, in that
order). Figures are printed as measured and written to DIR/figures.json
(default out/bench), with the machine they were measured on. Nothing here
asserts a time: compare the ratios printed side by side.
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import bench_core
import bench_dask
import bench_fmu
import bench_libm
import bench_memory
import bench_scipy
import bench_startup
from common import ROOT, machine

SECTIONS = {"core": bench_core.main, "libm": bench_libm.main, "fmu": bench_fmu.main, "scipy": bench_scipy.main,
            "startup": bench_startup.main, "memory": bench_memory.main, "dask": bench_dask.main}


def main(argv) -> int:
    out = ROOT / "out" / "bench"
    if "--out" in argv:
        i = argv.index("--out")
        out, argv = Path(argv[i + 1]), argv[:i] + argv[i + 2:]
    names = argv or list(SECTIONS)
    unknown = [name for name in names if name not in SECTIONS]
    if unknown:
        print(f"unknown section(s) {unknown}; known: {', '.join(SECTIONS)}", file=sys.stderr)
        return 2
    info = machine()
    print("machine: " + ", ".join(f"{key} {value}" for key, value in info.items()))
    figures = {"machine": info, "command": "python bench/run_all.py " + " ".join(names)}
    for name in names:
        start, load = time.perf_counter(), os.getloadavg()[0]
        figures[name] = SECTIONS[name]()
        figures[name + "_load_average"] = [load, os.getloadavg()[0]]
        print(f"  ({name}: {time.perf_counter() - start:.0f} s; 1-minute load average {load:.2f} before, "
              f"{os.getloadavg()[0]:.2f} after: other processes on this {info['nproc']}-core machine "
              "slow every figure)")
    out.mkdir(parents=True, exist_ok=True)
    (out / "figures.json").write_text(json.dumps(figures, indent=2, default=str))
    print(f"\nwrote {out / 'figures.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
