"""The environment a non-Python FMI host needs for our pythonfmu FMUs (`shearer host-env` prints it).

pythonfmu's binary embeds the Python interpreter but does not link libpython:
a host that is itself Python (fmpy, libcosimpy, ecospy) has it loaded already,
a C/C++ host (the ecos or cosim command-line tools, a commercial tool) does
not. Such a host needs libpython preloaded, PYTHONHOME at this interpreter's
prefix (its standard library) and PYTHONPATH at the site-packages with numpy
(and numba, when installed).

The ecos engine (ecospy's libecosc.so and its `ecos` command line) needs
libtbb.so.12, which it finds neither by RUNPATH nor on a fresh machine: the
`tbb` wheel from PyPI puts it into the environment's lib/ folder, and
`load_tbb()` (for ecospy in this process) and `LD_LIBRARY_PATH` from
`host_environment()` (for the command line) make it found.

    eval "$(shearer host-env)"
"""
from __future__ import annotations

import ctypes
import os
import sys
import sysconfig
from importlib import metadata
from pathlib import Path

TBB_LIBRARY = "libtbb.so.12"
PYTHON_VARIABLES = ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH")   # what pythonfmu FMUs need in a C host


def host_environment(base=None) -> dict:
    """LD_PRELOAD, PYTHONHOME, PYTHONPATH for the running interpreter, and
    LD_LIBRARY_PATH with the tbb wheel's folder first (base: the environment
    whose LD_LIBRARY_PATH is extended, default os.environ)."""
    library = os.path.join(sysconfig.get_config_var("LIBDIR") or "", sysconfig.get_config_var("LDLIBRARY") or "")
    site = dict.fromkeys((sysconfig.get_path("purelib"), sysconfig.get_path("platlib")))
    env = {"LD_PRELOAD": library, "PYTHONHOME": sys.base_prefix, "PYTHONPATH": os.pathsep.join(site)}
    env.update(library_path_environment(base))
    return env


def tbb_library() -> Path | None:
    """libtbb.so.12 as installed by the `tbb` wheel, or None if that wheel is missing."""
    try:
        files = metadata.files("tbb") or []
    except metadata.PackageNotFoundError:
        return None
    for file in files:
        if file.name == TBB_LIBRARY:
            return Path(file.locate()).resolve()
    return None


def library_path_environment(base=None) -> dict:
    """{"LD_LIBRARY_PATH": ...} with the tbb wheel's folder first; {} without the wheel."""
    library = tbb_library()
    if library is None:
        return {}
    current = (os.environ if base is None else base).get("LD_LIBRARY_PATH", "")
    return {"LD_LIBRARY_PATH": os.pathsep.join(filter(None, (str(library.parent), current)))}


def load_tbb() -> None:
    """Load the tbb wheel's libtbb.so.12 into this process, so that ecospy's
    libecosc.so (no RUNPATH) resolves it; without the wheel, leave it to the system."""
    library = tbb_library()
    if library is not None:
        ctypes.CDLL(str(library), mode=ctypes.RTLD_GLOBAL)


def problems(env: dict) -> list:
    out = []
    if not env["LD_PRELOAD"].endswith(".so") and ".so." not in env["LD_PRELOAD"]:
        out.append(f"{env['LD_PRELOAD']} is not a shared library: this Python was built without "
                   "--enable-shared, so a C host cannot load pythonfmu FMUs with it")
    elif not os.path.isfile(env["LD_PRELOAD"]):
        out.append(f"{env['LD_PRELOAD']} does not exist")
    for folder in [env["PYTHONHOME"]] + env["PYTHONPATH"].split(os.pathsep):
        if not os.path.isdir(folder):
            out.append(f"{folder} does not exist")
    if "LD_LIBRARY_PATH" not in env:
        out.append(f"the tbb wheel is not installed: the ecos engine cannot find {TBB_LIBRARY} "
                   "(pip install tbb)")
    return out
