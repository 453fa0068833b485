"""Shared pieces of the benchmarks: the machine, timing, fresh processes, the FMUs.

Benchmarks print figures and ratios measured in one run; they never assert a
time. Each section returns a dict of figures that bench/run_all.py collects.
"""
from __future__ import annotations

import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
BUILD = ROOT / "build"
BENCH_BUILD = BUILD / "bench"
PROBE = HERE / "fmu_probe.py"
NULL_SCRIPT = HERE / "null_fmu" / "null_shearer_fmu.py"


def machine() -> dict:
    """nproc, CPU model, Python and library versions."""
    import numpy

    model = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    versions = {"python": platform.python_version(), "numpy": numpy.__version__}
    for name in ("numba", "scipy", "fmpy", "pythonfmu", "dask", "distributed", "pandas"):
        try:
            versions[name] = __import__(name).__version__
        except ImportError:
            versions[name] = None
    return {"nproc": os.cpu_count(), "cpu": model, "platform": platform.platform(), **versions}


def best_of(function, repeat=3):
    """(smallest wall time in s over repeat calls, the last call's result)."""
    best, result = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - start)
    return best, result


def fresh(args, env=None, timeout=900) -> dict:
    """Run `python bench/fmu_probe.py args...` in a new process; its JSON output."""
    full_env = dict(os.environ, **(env or {}))
    done = subprocess.run([sys.executable, str(PROBE), *map(str, args)], capture_output=True,
                          text=True, env=full_env, timeout=timeout)
    if done.returncode != 0:
        raise RuntimeError(f"probe {args} failed ({done.returncode}):\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def _sources() -> list:
    """What an FMU is built from (the Makefile's FMU rule's prerequisites): a change to any of them
    means a rebuild."""
    patterns = ("fmu_src/*.py", "fmu_src/shearer_fmi_glue/*.py", "fmu_src/shim/*.c", "fmu_src/native/*.h",
                "shearer_core/*.py", "shearer_core/_dostep.[ch]", "shearer_host/*.py")
    return [NULL_SCRIPT, *(path for pattern in patterns for path in ROOT.glob(pattern))]


def _stale(fmu: Path) -> bool:
    return not fmu.exists() or fmu.stat().st_mtime < max(path.stat().st_mtime for path in _sources())


def platform_libm(c_source: str) -> str:
    """A generated C source with the kernel's own sin, cos and sincos calls turned into the platform's
    (libm's sin and cos; a compiler may fuse the pair into its sincos): the reference the bench
    compares our libm with. The kernels themselves never call the platform's."""
    import re

    text = re.sub(r"\bshearer_sincos\((\w+), &(\w+), &(\w+)\);", r"\2 = sin(\1); \3 = cos(\1);", c_source)
    text = re.sub(r"(?<!double )\bshearer_(sin|cos)\(", r"\1(", text)
    if text == c_source:
        raise ValueError("no call of the kernel's own sin, cos or sincos in this C source")
    return text


def coal_shearer_fmu() -> Path:
    """build/CoalShearer.fmu (what `make fmu` builds); rebuilt here if missing or older than its sources."""
    fmu = BUILD / "CoalShearer.fmu"
    if _stale(fmu):
        from shearer_host.build import build
        build("CoalShearer", BUILD)
    return fmu


def native_fmu() -> Path:
    """build/native/CoalShearer.fmu (what `make fmu-native` builds); built here if missing."""
    from shearer_host.layout import native_dir
    from shearer_host.native import build

    fmu = native_dir(BUILD) / "CoalShearer.fmu"
    return fmu if fmu.exists() else build(native_dir(BUILD))


def null_fmu() -> Path:
    """The no-physics NullShearer FMU, rebuilt when older than its script, the glue or the core."""
    fmu = BENCH_BUILD / "NullShearer.fmu"
    if _stale(fmu):
        from shearer_host.build import FMU_SRC, build
        # pythonfmu imports the script to find its class: the glue must be importable
        # (in the FMU it is bundled next to the script, as for CoalShearer).
        if str(FMU_SRC) not in sys.path:
            sys.path.insert(0, str(FMU_SRC))
        fmu = build("NullShearer", BENCH_BUILD, script=NULL_SCRIPT)
    return fmu


def pythonfmu_variants() -> list:
    """(key, label, fmu, environment) of the pythonfmu FMUs the FMU sections measure,
    the no-physics baseline first; CoalShearer with each of its doStep backends."""
    shearer, null = coal_shearer_fmu(), null_fmu()
    return [("null", "NullShearer (no physics, same glue)", null, {}),
            ("c", "CoalShearer, compiled C doStep (default)", shearer, {}),
            ("numba", "CoalShearer, SHEARER_FMU_BACKEND=numba", shearer, {"SHEARER_FMU_BACKEND": "numba"}),
            ("python", "CoalShearer, SHEARER_FMU_BACKEND=python", shearer, {"SHEARER_FMU_BACKEND": "python"})]


def native_variants() -> list:
    """(key, label, fmu, environment) of the native CoalShearer (C, no Python inside)."""
    return [("native", "CoalShearer native (C, build/native)", native_fmu(), {})]


def show(title, rows):
    """Print a section: rows of (label, value, unit or note)."""
    print(f"\n== {title}")
    for label, value, unit in rows:
        text = f"{value:,.4g}" if isinstance(value, float) else str(value)
        print(f"  {label:<58} {text:>12} {unit}")


# -- tables: what a section measured, as markdown (out/bench/<section>.md; bench/README.md quotes them)

def number(value, digits=3) -> str:
    """value with `digits` significant digits (at least the integer part), thousands separated."""
    if value is None:
        return "-"
    if value == 0 or not isinstance(value, (int, float)):
        return str(value)
    magnitude = math.floor(math.log10(abs(value)))
    decimals = max(0, digits - 1 - magnitude)
    return f"{value:,.{decimals}f}"


def ratio(numerator, denominator, unit="", digits=3) -> str:
    """'R x (A unit / B unit)': a ratio beside its own operands as they are displayed, so a
    reader, and tests/test_bench_readme.py, can check that R is A / B."""
    unit = f" {unit}" if unit else ""
    return (f"{number(numerator / denominator, digits)} x "
            f"({number(numerator, digits)}{unit} / {number(denominator, digits)}{unit})")


def median_of(values, digits=3) -> str:
    """'median R of [a, b, ...]': a median beside the values it is the median of (checked too)."""
    shown = [number(v, digits) for v in values]
    return f"median {number(statistics.median(values), digits)} of [{', '.join(shown)}]"


def table(header, rows) -> str:
    """A markdown table; the first column left-aligned, the others right-aligned."""
    lines = ["| " + " | ".join(header) + " |", "| --- |" + " ---: |" * (len(header) - 1)]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return "\n".join(lines)


def verdict(value, target) -> str:
    return "met" if value <= target else "missed"


def header(section, command, quick, loads=None) -> str:
    """The first lines of a section's markdown file: which run it is (date, load, machine,
    command). A quick run says so: bench/update_readme.py refuses to paste it."""
    info = machine()
    when = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    load = "" if loads is None else f"; 1-minute load average {loads[0]:.2f} before, {loads[1]:.2f} after"
    versions = ", ".join(f"{k} {info[k]}" for k in ("python", "numpy", "numba", "scipy", "fmpy", "pythonfmu", "dask")
                         if info.get(k))
    lines = [f"<!-- section {section}; {'QUICK' if quick else 'full'} run -->",
             f"Measured {when} by `{command}`{load}; {info['nproc']} cores, {info['cpu']}, {info['platform']}; "
             f"{versions}."]
    if quick:
        lines.append("**Quick run (`--quick`): fewer rounds and shorter runs, to check the machinery; "
                     "not the figures.**")
    return "\n".join(lines) + "\n"


def section_cli(doc, section, main, markdown, extra=None) -> int:
    """The command line of one bench script: --quick, --out DIR (write DIR/<section>.md) and
    the script's own options (extra(parser) adds them; they are passed to main by name)."""
    import argparse

    parser = argparse.ArgumentParser(description=doc.split("\n\n")[0], epilog=doc,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fewer rounds, shorter runs: checks the machinery")
    parser.add_argument("--out", type=Path, help=f"also write the section's tables to OUT/{section}.md")
    if extra:
        extra(parser)
    args = vars(parser.parse_args())
    out = args.pop("out")
    loads = [os.getloadavg()[0]]
    figures = main(**args)
    loads.append(os.getloadavg()[0])
    text = header(section, "python " + " ".join([f"bench/{Path(sys.argv[0]).name}", *sys.argv[1:]]),
                  args["quick"], loads) + "\n" + markdown(figures)
    print("\n" + text)
    if out:
        out.mkdir(parents=True, exist_ok=True)
        (out / f"{section}.md").write_text(text)
        print(f"wrote {out / f'{section}.md'}")
    return 0
