"""A Python host that ran the FMU exits cleanly: pythonfmu 0.7's exit-time
use-after-free is patched out of the built binary (shearer_host/binary_patch.py,
docs/fmu.md "A patched pythonfmu binary").

Whether the unpatched binary aborts a host depends on the heap layout (here: a
third of plain runs, MALLOC_CHECK_/MALLOC_PERTURB_/tcache settings do not make it
reliable, since the freed block is read where glibc keeps its own pointers). So
the checks are: the binary holds exactly the one-byte patch (static, exact);
valgrind, which sees every read of freed memory, finds the use-after-free in
the unpatched binary and none in ours, in the same run (when valgrind is
installed, as on this project's CI machine; the skip is reported otherwise);
and hosts taking each exit path (instances freed, an instance never freed,
two FMUs) exit with status 0."""
from __future__ import annotations

import os
import re
import subprocess
import sys
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

import pythonfmu
from fmu_host import host_script
from system_tools import require_tool
from shearer_host.binary_patch import SYMBOL, _symbol_file_offset, patch_library

ORIGINAL = Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64" / "libpythonfmu-export.so"
LIBRARY = "binaries/linux64/CoalShearer_pythonfmu.so"   # pythonfmu's, behind the life-cycle shim
SHIM = "binaries/linux64/CoalShearer.so"

_SIMULATE = """
import sys, fmpy
result = fmpy.simulate_fmu(sys.argv[1], stop_time=float(sys.argv[2]), output_interval=1e-3)
print(len(result))
"""
# an instance that is never freed, and a second FMU in the same process
_LEFT_OPEN = host_script("""
for k, path in enumerate(sys.argv[1:]):
    fmu, _ = open_fmu(path, f"open{k}")
    for i in range(10):
        fmu.doStep(currentCommunicationPoint=i * 1e-3, communicationStepSize=1e-3)
print("stepped", len(sys.argv) - 1)
""")


def _library(fmu):
    with zipfile.ZipFile(fmu) as archive:
        return archive.read(LIBRARY)


def test_built_fmu_carries_exactly_the_one_byte_patch(coal_shearer_fmu):
    with zipfile.ZipFile(coal_shearer_fmu) as fmu:
        libraries = [n for n in fmu.namelist() if n.startswith("binaries/linux64/")]
    assert sorted(libraries) == sorted([SHIM, LIBRARY])
    ours, original = _library(coal_shearer_fmu), ORIGINAL.read_bytes()
    assert patch_library(ours)[1] == "already patched"
    offset = _symbol_file_offset(original, SYMBOL)
    assert len(ours) == len(original)
    differing = [i for i, (a, b) in enumerate(zip(ours, original)) if a != b]
    # endbr64; push %rbp -> endbr64; ret: the destructor returns before touching anything
    assert differing == [offset + 4]
    assert original[offset:offset + 5] == bytes.fromhex("f30f1efa55") and ours[offset + 4] == 0xC3


def _unpatched_copy(fmu, folder):
    """The same FMU with pythonfmu's original library (the control of the valgrind check)."""
    copy = folder / "unpatched" / Path(fmu).name
    copy.parent.mkdir(parents=True)
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(copy, "w", zipfile.ZIP_DEFLATED) as target:
        for info in source.infolist():
            target.writestr(info, ORIGINAL.read_bytes() if info.filename == LIBRARY else source.read(info))
    return copy


def _freed_memory_uses(fmu, folder):
    """valgrind memcheck records of a run of `fmu` whose stack is in the FMU's library."""
    log = folder / f"valgrind-{Path(fmu).parent.name}.log"
    env = dict(os.environ, SHEARER_JIT="0")     # no JIT: seconds, not minutes, under valgrind
    # Python's own allocator confuses memcheck in Python's frames; only the FMU library's count
    done = subprocess.run(["valgrind", "--tool=memcheck", "--leak-check=no", "--undef-value-errors=no",
                           "--num-callers=8",
                           f"--log-file={log}", sys.executable, "-c", _SIMULATE, str(fmu), "0.005"],
                          capture_output=True, text=True, timeout=600, env=env, cwd=folder)
    assert done.stdout.strip() == "6", done.stderr[-2000:]
    records = re.split(r"==\d+== \n", log.read_text())
    # in pythonfmu's library or in the shim in front of it
    return [r for r in records if re.search(r"Invalid (read|write|free)", r) and
            (Path(LIBRARY).name in r or Path(SHIM).name in r)]


@pytest.mark.valgrind
def test_valgrind_finds_the_use_after_free_in_the_unpatched_binary_and_none_in_ours(coal_shearer_fmu, tmp_path):
    require_tool("valgrind", "the exit-time use-after-free is checked by the byte check and plain runs only")
    control = _unpatched_copy(coal_shearer_fmu, tmp_path)
    with ThreadPoolExecutor(2) as pool:
        unpatched, ours = pool.map(lambda fmu: _freed_memory_uses(fmu, tmp_path), [control, coal_shearer_fmu])
    assert any("finalizePythonInterpreter" in r and "free'd" in r for r in unpatched), unpatched
    assert ours == []


def test_python_hosts_exit_cleanly_on_every_exit_path(coal_shearer_fmu, tmp_path):
    from shearer_host.build import build

    cutting_load = build("CuttingLoad", tmp_path / "fmus")
    # a cold numba cache (compiling inside the FMU) made the unpatched binary abort most often
    env = dict(os.environ, SHEARER_CACHE_DIR=str(tmp_path / "cache"))
    env.pop("SHEARER_JIT", None)
    runs = [([_SIMULATE, str(coal_shearer_fmu), "0.05"], "51"),
            ([_LEFT_OPEN, str(coal_shearer_fmu)], "stepped 1"),
            ([_LEFT_OPEN, str(coal_shearer_fmu), str(cutting_load)], "stepped 2")]
    for args, expected in runs:
        done = subprocess.run([sys.executable, "-c", *args], env=env, capture_output=True, text=True,
                              timeout=300, cwd=tmp_path)
        assert done.returncode == 0, f"{args[1:]}: rc {done.returncode}: {done.stderr[-2000:]}"
        assert done.stdout.strip() == expected
