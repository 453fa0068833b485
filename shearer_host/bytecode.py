"""The FMU's Python, quick to import at instantiation: its bytecode, and pythonfmu without its builder.

A host extracts a pythonfmu FMU anew for every process (fmpy: a fresh temporary folder), and
pythonfmu leaves __pycache__ out of the archive, so each instantiation compiled every bundled
module from source: about 40 ms of a 0.1 s cold start on the bench machine, quiet (bench/README.md,
"Issue 27's targets"). `add_bytecode` puts each resources/**.py's .pyc beside it in the archive,
compiled by the building Python and checked by hash (PEP 552, py_compile's CHECKED_HASH): the
import reads it when the source's hash matches, whatever the extraction's timestamps, and compiles
the source as before when not; another Python version looks for its own tag and ignores these.

`defer_pythonfmu_builder`: the bundled pythonfmu's __init__ imports its FmuBuilder, and with it
argparse, logging, xml.dom.minidom, zipfile, tempfile and inspect, which a slave never uses (about
a third of `import pythonfmu`); the FMU's copy imports it when first asked for instead.
"""
from __future__ import annotations

import importlib.util
import py_compile
import tempfile
import zipfile
from pathlib import Path

PYTHONFMU_INIT = "resources/pythonfmu/__init__.py"
_EAGER_BUILDER = "from .builder import FmuBuilder\n"
_LAZY_BUILDER = '''

def __getattr__(name):
    """FmuBuilder, imported when first asked for (shearer_host.bytecode: a slave never builds)."""
    if name == "FmuBuilder":
        from .builder import FmuBuilder
        return FmuBuilder
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
'''


def defer_pythonfmu_builder(fmu: Path) -> bool:
    """Rewrite the FMU's pythonfmu/__init__.py to import FmuBuilder on first use; False (the
    archive unchanged) if its __init__ is not pythonfmu 0.7's, which imports it first thing."""
    with zipfile.ZipFile(fmu) as archive:
        entries = [(info, archive.read(info.filename)) for info in archive.infolist()]
    init = next((text.decode() for info, text in entries if info.filename == PYTHONFMU_INIT), "")
    if init.count(_EAGER_BUILDER) != 1:
        return False
    lazy = (init.replace(_EAGER_BUILDER, "") + _LAZY_BUILDER).encode()
    with zipfile.ZipFile(fmu, "w") as archive:
        for info, text in entries:
            archive.writestr(info, lazy if info.filename == PYTHONFMU_INIT else text)
    return True


def add_bytecode(fmu: Path) -> list:
    """Add a checked-hash .pyc to the FMU for every resources/**.py that has none; returns their
    names in the archive."""
    with zipfile.ZipFile(fmu) as archive:
        names = set(archive.namelist())
        sources = {name: archive.read(name) for name in sorted(names)
                   if name.startswith("resources/") and name.endswith(".py")}
    added = []
    with tempfile.TemporaryDirectory(prefix="shearer_pyc_") as tmp, \
            zipfile.ZipFile(fmu, "a", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, text in sources.items():
            source = Path(tmp) / name
            source.parent.mkdir(parents=True, exist_ok=True)
            source.write_bytes(text)
            compiled = Path(importlib.util.cache_from_source(str(source)))
            arcname = compiled.relative_to(tmp).as_posix()
            if arcname in names:
                continue
            py_compile.compile(str(source), cfile=str(compiled), dfile=name, doraise=True,
                               invalidation_mode=py_compile.PycInvalidationMode.CHECKED_HASH)
            archive.write(compiled, arcname)
            added.append(arcname)
    return added
