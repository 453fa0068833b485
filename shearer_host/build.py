"""Build the project's FMUs into build/ with pythonfmu.

    python -m shearer_host.build [CoalShearer ...]

Each FMU bundles, in its resources/, the slave script, the shared glue module
and the shearer_core modules the slaves import (RUNTIME_MODULES), so it runs in any
Python that has numpy, with the project not installed. CoalShearer also
carries the compiled doStep (shearer_core/_dostep.c, built here with
shearer_core.compiled) in resources/dostep/<platform>/: linux64 with the
machine's cc, win64 when x86_64-w64-mingw32-gcc is on PATH. Its slave loads
the one that fits the host (and falls back to numba or Python without it).
"""
from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path

from shearer_core import interface

from .binary_patch import patch_fmu
from .model_description import complete_fmu

ROOT = Path(__file__).resolve().parent.parent
FMU_SRC = ROOT / "fmu_src"
BUILD = ROOT / "build"

# FMU name -> slave script in fmu_src (module names must be unique across FMUs:
# a host process that loads two FMUs imports each module name only once).
FMUS = {
    "CoalShearer": "coal_shearer_fmu.py",
    "CuttingLoad": "cutting_load_fmu.py",
    "HydraulicCylinder": "hydraulic_cylinder_fmu.py",
}
_GLUE = "shearer_fmi_glue.py"
# What each FMU bundles of shearer_core: the modules its slave or any other slave
# imports (with the glue's), named here so that a look at this table tells what a
# change rebuilds; tests/host/test_bundles.py checks it against the import
# statements and against the built FMUs. The same list for every FMU: pythonfmu
# FMUs share the host's sys.modules, so a process that loads several imports
# shearer_core from whichever it loads first (ecos loads CuttingLoad before
# CoalShearer), and that copy must hold what every slave needs (CoalShearer's
# `compiled` too). "__init__" is the package itself.
_RUNTIME = ("__init__", "_kernel", "backend", "compiled", "dostep", "hydraulics", "integrator", "interface",
            "loads", "model", "params", "stepper", "trace_csv")
RUNTIME_MODULES = dict.fromkeys(("CoalShearer", "CuttingLoad", "HydraulicCylinder", "NullShearer"), _RUNTIME)
# FMU name -> its variables (shearer_core.interface): what its modelDescription.xml declares.
VARIABLES = {"CoalShearer": interface.VARIABLES, "CuttingLoad": interface.CUTTING_LOAD,
             "HydraulicCylinder": interface.HYDRAULIC_CYLINDER, "NullShearer": interface.VARIABLES}
# FMUs that carry the compiled doStep, and where in resources/ (the slave looks there).
COMPILED = frozenset({"CoalShearer"})
DOSTEP_DIR = "dostep"
DOSTEP_NAME = "shearer_dostep"
WIN64_CC = "x86_64-w64-mingw32-gcc"
_OPTIONS = dict(needsExecutionTool=False, canHandleVariableCommunicationStepSize=True,
                canGetAndSetFMUstate=True, canSerializeFMUstate=True)


def bundle_core(dest: Path, modules) -> Path:
    """Copy the named shearer_core modules (names without .py) to dest/shearer_core."""
    source = ROOT / "shearer_core"
    target = dest / "shearer_core"
    target.mkdir()
    for name in modules:
        shutil.copy2(source / f"{name}.py", target / f"{name}.py")
    return target


def compile_dostep(dest: Path) -> list:
    """Compile the C doStep for each platform this machine can build for into
    dest/<platform>/; returns the libraries made (none, with a warning, when
    there is no compiler: the FMU then runs numba or Python)."""
    from shearer_core import compiled

    dest.mkdir(parents=True, exist_ok=True)
    targets = []
    if sys.platform.startswith("linux") and os.uname().machine == "x86_64":
        targets.append(("linux64", compiled.compiler()))
    if shutil.which(WIN64_CC):
        targets.append(("win64", shutil.which(WIN64_CC)))
    made = []
    for platform, cc in targets:
        if cc is None:
            print(f"warning: no C compiler for {platform}: the FMU will step with numba or Python there",
                  file=sys.stderr)
            continue
        made.append(compiled.build(dest / platform, cc=cc, name=DOSTEP_NAME))
    return made


def build(name: str, dest: Path = BUILD, script: Path | None = None, with_dostep: bool = True) -> Path:
    """Build one FMU; returns the path of the .fmu file. script: a slave script
    outside fmu_src (e.g. bench/null_fmu), built with the same glue and patch.
    with_dostep=False leaves the compiled doStep out (to exercise the fallback)."""
    from pythonfmu.builder import FmuBuilder

    script = FMU_SRC / FMUS[name] if script is None else Path(script)
    dest.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="shearer_fmu_") as tmp:
        files = [bundle_core(Path(tmp), RUNTIME_MODULES[name]), FMU_SRC / _GLUE]
        if name in COMPILED and with_dostep:
            compile_dostep(Path(tmp) / DOSTEP_DIR)
            files.append(Path(tmp) / DOSTEP_DIR)
        fmu = Path(FmuBuilder.build_FMU(script, dest=dest, project_files=files, **_OPTIONS))
    complete_fmu(fmu, VARIABLES[name])   # units, min, exact starts, ModelStructure
    for note in patch_fmu(fmu):
        if "made a no-op" not in note:
            print(f"warning: {fmu.name}: {note}", file=sys.stderr)
    return fmu


def main(argv=None) -> int:
    names = (sys.argv[1:] if argv is None else argv) or list(FMUS)
    for name in names:
        if name not in FMUS:
            print(f"unknown FMU {name!r}; known: {', '.join(FMUS)}", file=sys.stderr)
            return 2
        print(f"built {build(name)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
