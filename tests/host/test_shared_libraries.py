"""Every shared library in the venv resolves from the venv itself and the few system
libraries any machine with Python, make and a C compiler has (README): nothing
resolves because of something installed by hand (as libtbb12 once was, issue 9).

`ldd` on every ELF file in the venv (extension modules, numba/llvmlite, fmpy's,
libcosimpy's, ecospy's library and executables, the tbb wheel's) and on the built
FMU's binary, in the environment the engines give them (shearer_host.host_env:
libtbb on LD_LIBRARY_PATH for the ecos command line, loaded first for ecospy)."""
from __future__ import annotations

import os
import re
import subprocess
import sys
import sysconfig
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from shearer_host.host_env import TBB_LIBRARY, library_path_environment, tbb_library

VENV = Path(sys.prefix).resolve()
# What a machine with Python, make and a C compiler has outside the venv: the C
# library, the C/C++ compiler's runtime (gcc brings libgomp and libatomic) and
# zlib (Python's own zlib module links it). Plus the interpreter's libpython.
BASE_SYSTEM = re.compile(r"(ld-linux[-\w.]*|lib(c|m|dl|pthread|rt|util|resolv|gcc_s|stdc\+\+|gomp|atomic|z))"
                         r"\.so[.\d]*")
# Folders whose libraries are no top-level objects: auditwheel's vendored copies
# (loaded as dependencies of their package's extension modules, whose RPATH finds
# them: checked through those), and fmpy's sundials (fmpy loads them in order,
# each finding the previous by soname: checked by loading them).
VENDORED = re.compile(r"/[\w.-]+\.libs/|/fmpy/sundials/")
# What needs the engines' LD_LIBRARY_PATH: ecospy (libtbb) and the tbb wheel's own
# libraries in the venv's lib/ (no RUNPATH: they find each other, and libhwloc for
# tbb's optional NUMA plug-ins, through that folder; libtbb itself needs none).
# numba's tbb threading layer needs libtbb too; numba loads it only for parallel=True
# (not used here) and otherwise falls back to its own.
NEEDS_LIBRARY_PATH = {"ecospy/binaries/libecosc.so", "ecospy/binaries/ecos",
                      "numba/np/ufunc/tbbpool" + sysconfig.get_config_var("EXT_SUFFIX")}


def _is_elf(path: Path) -> bool:
    with open(path, "rb") as stream:
        return stream.read(4) == b"\x7fELF"


def _objects():
    found = []
    for path in sorted((VENV / "lib").rglob("*")):
        if path.is_file() and not path.is_symlink() and not VENDORED.search(str(path)) and _is_elf(path):
            found.append(path)
    return found


def _environment(library_path: bool) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("LD_LIBRARY_PATH", "LD_PRELOAD")}
    return dict(env, **library_path_environment({})) if library_path else env


def _ldd(path: Path, env: dict, relocations=False) -> str:
    done = subprocess.run(["ldd", "-r", str(path)] if relocations else ["ldd", str(path)],
                          capture_output=True, text=True, env=env, timeout=60)
    return done.stdout + done.stderr


def _resolved(output: str) -> dict:
    """{needed name: path or 'not found'} from ldd's output."""
    found = {}
    for line in output.splitlines():
        match = re.match(r"\s*(\S+) => (not found|(\S+) \(0x[0-9a-f]+\))", line)
        if match:
            found[match.group(1)] = match.group(3) or "not found"
    return found


def _name(path: Path) -> str:
    text = str(path.relative_to(VENV))
    return re.sub(r"^lib/python[\d.]+/site-packages/", "", text)


@pytest.fixture(scope="module")
def linked():
    objects = _objects()
    assert len(objects) > 100, "the venv's shared libraries were not found"
    with ThreadPoolExecutor(4) as pool:
        bare = list(pool.map(lambda p: _resolved(_ldd(p, _environment(False))), objects))
        engines = list(pool.map(lambda p: _resolved(_ldd(p, _environment(True))), objects))
    return {_name(p): (b, e) for p, b, e in zip(objects, bare, engines)}


def test_the_check_covers_the_libraries_the_tests_load(linked):
    names = set(linked)
    for expected in ("ecospy/binaries/libecosc.so", "ecospy/binaries/ecos", "libcosimpy/libcosimc/libcosimc.so",
                     "llvmlite/binding/libllvmlite.so", "fmpy/logging/linux64/logging.so", f"lib/{TBB_LIBRARY}"):
        assert any(n == expected or n.startswith(expected + ".") for n in names), expected
    assert any(n.startswith("numba/") for n in names) and any(n.startswith("numpy/") for n in names)


def test_every_library_resolves_in_the_engines_environment(linked):
    missing = {name: [lib for lib, path in engines.items() if path == "not found"]
               for name, (_, engines) in linked.items()}
    assert {name: libs for name, libs in missing.items() if libs} == {}


def test_only_ecospy_and_tbb_need_the_library_path_the_engines_set(linked):
    needing = {name for name, (bare, _) in linked.items() if "not found" in bare.values()}
    wheel = {name for name in needing if name.startswith("lib/") and "/" not in name[4:]}
    assert needing - wheel == NEEDS_LIBRARY_PATH
    assert not any(n == f"lib/{TBB_LIBRARY}" or n.startswith(f"lib/{TBB_LIBRARY}.") for n in wheel)
    assert tbb_library() is not None and tbb_library().is_relative_to(VENV)


def _outside_the_venv(resolved: dict) -> dict:
    return {lib: path for lib, path in resolved.items() if path != "not found"
            and not Path(path).resolve().is_relative_to(VENV)
            and not Path(path).resolve().is_relative_to(Path(sys.base_prefix).resolve())}


def test_nothing_resolves_from_the_system_but_the_c_runtime_and_zlib(linked):
    foreign = {}
    for name, (_, engines) in linked.items():
        for lib, path in _outside_the_venv(engines).items():
            if not BASE_SYSTEM.fullmatch(lib):
                foreign.setdefault(lib, (path, name))
    assert foreign == {}, "resolved from a system package a fresh machine may lack: " + \
        ", ".join(f"{lib} at {path} (for {name})" for lib, (path, name) in foreign.items())


def test_the_check_names_a_system_library_installed_by_hand():
    """The check can fail: a library found outside the venv and the base set is named."""
    resolved = _resolved("\tlibtbb.so.12 => /usr/lib/x86_64-linux-gnu/libtbb.so.12 (0x00007f0000000000)\n"
                         "\tlibc.so.6 => /lib/x86_64-linux-gnu/libc.so.6 (0x00007f0000001000)\n"
                         "\tlibhwloc.so.15 => not found\n")
    assert resolved["libhwloc.so.15"] == "not found"
    foreign = [lib for lib in _outside_the_venv(resolved) if not BASE_SYSTEM.fullmatch(lib)]
    assert foreign == ["libtbb.so.12"]


def test_fmpys_sundials_load_in_a_bare_environment():
    done = subprocess.run([sys.executable, "-c", "import fmpy.sundials.libraries as s; print(s.sundials_cvode)"],
                          capture_output=True, text=True, env=_environment(False), timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]


def test_the_fmu_binary_lacks_only_libpython_which_its_host_provides(coal_shearer_fmu, tmp_path):
    """pythonfmu's library does not link libpython (by design: a Python host has it
    loaded; a C host preloads it, `shearer host-env`): every other symbol resolves.
    The life-cycle shim in front of it (shearer_host/shim.py) needs libc and names
    one Python object, so that it too fails to load in a process without Python."""
    from shearer_host.shim import inner_name

    with zipfile.ZipFile(coal_shearer_fmu) as fmu:
        names = [n for n in fmu.namelist() if n.startswith("binaries/linux64/")]
        fmu.extractall(tmp_path, names)
    assert sorted(names) == [f"binaries/linux64/{n}" for n in ("CoalShearer.so", inner_name("CoalShearer"))]
    for name in names:
        output = _ldd(tmp_path / name, _environment(True), relocations=True)
        resolved = _resolved(output)
        assert "not found" not in resolved.values(), output
        undefined = re.findall(r"undefined symbol: (\S+)", output)
        if name.endswith(inner_name("CoalShearer")):
            assert undefined and all(re.match(r"_?Py", s) for s in undefined), sorted(set(undefined))
        else:   # the shim: the one Python object it names, so that it fails to load without Python too
            assert sorted(set(undefined)) == ["_Py_NoneStruct"], sorted(set(undefined))
        assert all(BASE_SYSTEM.fullmatch(lib) for lib in _outside_the_venv(resolved)), resolved
