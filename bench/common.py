"""Shared pieces of the benchmarks: the machine, timing, fresh processes, the FMUs.

Benchmarks print figures and ratios measured in one run; they never assert a
time. Each section returns a dict of figures that bench/run_all.py collects.
"""
from __future__ import annotations

import json
import os
import platform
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


def coal_shearer_fmu() -> Path:
    """build/CoalShearer.fmu (what `make fmu` builds); built here if missing."""
    fmu = BUILD / "CoalShearer.fmu"
    if not fmu.exists():
        from shearer_host.build import build
        build("CoalShearer", BUILD)
    return fmu


def native_fmu() -> Path:
    """build/native/CoalShearer.fmu (what `make fmu-native` builds); built here if missing."""
    from shearer_host.native import BUILD as NATIVE_BUILD, build

    fmu = NATIVE_BUILD / "CoalShearer.fmu"
    return fmu if fmu.exists() else build(NATIVE_BUILD)


def null_fmu() -> Path:
    """The no-physics NullShearer FMU, rebuilt when its script is newer."""
    fmu = BENCH_BUILD / "NullShearer.fmu"
    if not fmu.exists() or fmu.stat().st_mtime < NULL_SCRIPT.stat().st_mtime:
        from shearer_host.build import FMU_SRC, build
        # pythonfmu imports the script to find its class: the glue must be importable
        # (in the FMU it is bundled next to the script, as for CoalShearer).
        if str(FMU_SRC) not in sys.path:
            sys.path.insert(0, str(FMU_SRC))
        fmu = build("NullShearer", BENCH_BUILD, script=NULL_SCRIPT)
    return fmu


def show(title, rows):
    """Print a section: rows of (label, value, unit or note)."""
    print(f"\n== {title}")
    for label, value, unit in rows:
        text = f"{value:,.4g}" if isinstance(value, float) else str(value)
        print(f"  {label:<58} {text:>12} {unit}")
