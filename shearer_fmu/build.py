"""Build the project's FMUs into build/ with pythonfmu.

    python -m shearer_fmu.build [CoalShearer ...]

Each FMU bundles, in its resources/, the slave script, the shared glue module
and a copy of shearer_core without its development-only modules, so it runs
in any Python that has numpy, with the project not installed.
"""
from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

from .binary_patch import patch_fmu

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
_DEV_ONLY = ("derivation.py", "codegen.py", "codegen_c.py", "commands", "cli.py", "__pycache__")
_OPTIONS = dict(needsExecutionTool=False, canHandleVariableCommunicationStepSize=True,
                canGetAndSetFMUstate=True, canSerializeFMUstate=True)


def bundle_core(dest: Path) -> Path:
    """Copy shearer_core to dest/shearer_core without the development-only modules."""
    source = ROOT / "shearer_core"
    target = dest / "shearer_core"
    shutil.copytree(source, target, ignore=shutil.ignore_patterns(*_DEV_ONLY))
    return target


def build(name: str, dest: Path = BUILD, script: Path | None = None) -> Path:
    """Build one FMU; returns the path of the .fmu file. script: a slave script
    outside fmu_src (e.g. bench/null_fmu), built with the same glue and patch."""
    from pythonfmu.builder import FmuBuilder

    script = FMU_SRC / FMUS[name] if script is None else Path(script)
    dest.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="shearer_fmu_") as tmp:
        core = bundle_core(Path(tmp))
        fmu = Path(FmuBuilder.build_FMU(script, dest=dest, project_files=[core, FMU_SRC / _GLUE],
                                        **_OPTIONS))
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
