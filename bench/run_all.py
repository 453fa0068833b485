"""Run every benchmark section and save the figures and tables.

    .venv/bin/python bench/run_all.py [--out DIR] [--quick] [SECTION ...]

Sections: core, libm, fmu, c_host, scipy, startup, memory, dask, targets
(default: all, in that order; targets: issue 27's ratios alone, `make bench-targets`). Figures are printed as measured and written to DIR/figures.json
(default out/bench), with the machine they were measured on; each section's
tables to DIR/<section>.md, headed by the run (date, load, command), which
`bench/update_readme.py DIR` pastes into bench/README.md. --quick: fewer
rounds and shorter runs, to check the machinery (its tables say so and are
never pasted). Nothing here asserts a time: compare the ratios side by side.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import bench_c_host
import bench_core
import bench_dask
import bench_fmu
import bench_libm
import bench_memory
import bench_scipy
import bench_startup
import bench_targets
from common import ROOT, header, machine

# name -> module with main(quick=False) -> figures and markdown(figures) -> str; a new
# section is one more line here (and its markers in bench/README.md).
SECTIONS = {"core": bench_core, "libm": bench_libm, "fmu": bench_fmu, "c_host": bench_c_host, "scipy": bench_scipy,
            "startup": bench_startup, "memory": bench_memory, "dask": bench_dask, "targets": bench_targets}


def main(argv) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "bench", help="where to write (out/bench)")
    parser.add_argument("--quick", action="store_true", help="fewer rounds, shorter runs: checks the machinery")
    parser.add_argument("sections", nargs="*", metavar="SECTION", help=f"some of: {', '.join(SECTIONS)}")
    args = parser.parse_args(argv)
    names = args.sections or list(SECTIONS)
    unknown = [name for name in names if name not in SECTIONS]
    if unknown:
        parser.error(f"unknown section(s) {unknown}; known: {', '.join(SECTIONS)}")
    info = machine()
    print("machine: " + ", ".join(f"{key} {value}" for key, value in info.items()))
    command = " ".join(["python bench/run_all.py", *argv])
    figures = {"machine": info, "command": command, "quick": args.quick}
    args.out.mkdir(parents=True, exist_ok=True)
    for name in names:
        start, load = time.perf_counter(), os.getloadavg()[0]
        figures[name] = SECTIONS[name].main(quick=args.quick)
        loads = figures[name + "_load_average"] = [load, os.getloadavg()[0]]
        print(f"  ({name}: {time.perf_counter() - start:.0f} s; 1-minute load average {load:.2f} before, "
              f"{loads[1]:.2f} after: other processes on this {info['nproc']}-core machine "
              "slow every figure)")
        text = header(name, command, args.quick, loads) + "\n" + SECTIONS[name].markdown(figures[name])
        (args.out / f"{name}.md").write_text(text)
        print(f"wrote {args.out / f'{name}.md'}")
    (args.out / "figures.json").write_text(json.dumps(figures, indent=2, default=str))
    print(f"\nwrote {args.out / 'figures.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
