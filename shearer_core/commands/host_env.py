"""`shearer host-env`: the environment a non-Python FMI host needs for our FMUs.

pythonfmu's binary embeds the Python interpreter but does not link libpython:
a host that is itself Python (fmpy, libcosimpy, ecospy) has it loaded already,
a C/C++ host (the ecos or cosim command-line tools, a commercial tool) does
not. Such a host needs libpython preloaded, PYTHONHOME at this interpreter's
prefix (its standard library) and PYTHONPATH at the site-packages with numpy
(and numba, when installed).

    eval "$(shearer host-env)"
"""
from __future__ import annotations

import os
import shlex
import sys
import sysconfig


def add_arguments(parser):
    parser.add_argument("--check", action="store_true",
                        help="also check that the library and folders exist (exit 1 if not)")


def host_environment() -> dict:
    """LD_PRELOAD, PYTHONHOME, PYTHONPATH for the running interpreter."""
    library = os.path.join(sysconfig.get_config_var("LIBDIR") or "", sysconfig.get_config_var("LDLIBRARY") or "")
    site = dict.fromkeys((sysconfig.get_path("purelib"), sysconfig.get_path("platlib")))
    return {"LD_PRELOAD": library, "PYTHONHOME": sys.base_prefix, "PYTHONPATH": os.pathsep.join(site)}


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
    return out


def run(args) -> int:
    env = host_environment()
    for name, value in env.items():
        print(f"export {name}={shlex.quote(value)}")
    if args.check:
        found = problems(env)
        for problem in found:
            print(f"shearer host-env: {problem}", file=sys.stderr)
        return 1 if found else 0
    return 0
