"""Build the project's FMUs into build/ with pythonfmu.

    python -m shearer_host.build [CoalShearer ...]

Each FMU bundles, in its resources/, the slave script, the shared glue module
and the shearer_core modules it imports (RUNTIME_MODULES), so it runs in any
Python that has numpy, with the project not installed.
"""
from __future__ import annotations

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
# What each FMU bundles of shearer_core: exactly the modules its slave imports
# (with the glue's), named here so that a look at this table tells what a change
# rebuilds; tests/host/test_bundles.py checks it against the import statements
# and against the built FMUs. "__init__" is the package itself.
_STEPPING = ("__init__", "_kernel", "backend", "dostep", "hydraulics", "integrator", "interface", "loads",
             "model", "params", "stepper", "trace_csv")
RUNTIME_MODULES = {"CoalShearer": _STEPPING, "CuttingLoad": _STEPPING, "HydraulicCylinder": _STEPPING,
                   "NullShearer": _STEPPING}
# FMU name -> its variables (shearer_core.interface): what its modelDescription.xml declares.
VARIABLES = {"CoalShearer": interface.VARIABLES, "CuttingLoad": interface.CUTTING_LOAD,
             "HydraulicCylinder": interface.HYDRAULIC_CYLINDER, "NullShearer": interface.VARIABLES}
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


def build(name: str, dest: Path = BUILD, script: Path | None = None) -> Path:
    """Build one FMU; returns the path of the .fmu file. script: a slave script
    outside fmu_src (e.g. bench/null_fmu), built with the same glue and patch."""
    from pythonfmu.builder import FmuBuilder

    script = FMU_SRC / FMUS[name] if script is None else Path(script)
    dest.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="shearer_fmu_") as tmp:
        core = bundle_core(Path(tmp), RUNTIME_MODULES[name])
        fmu = Path(FmuBuilder.build_FMU(script, dest=dest, project_files=[core, FMU_SRC / _GLUE],
                                        **_OPTIONS))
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
