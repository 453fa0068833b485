"""Build the project's FMUs into build/ with pythonfmu.

    python -m shearer_host.build [CoalShearer ...]

Each FMU bundles, in its resources/, the slave script, the shared glue module
and the shearer_core modules it imports (RUNTIME_MODULES), so it runs in any
Python that has numpy, with the project not installed. CoalShearer also
carries the compiled doStep (shearer_core/_dostep.c, built here with
shearer_host.toolchain: zig cc, or $CC for this machine) in
resources/dostep/<platform>/ for every FMI 2.0 platform: linux64, win64,
darwin64. Its slave loads the one that fits the host (and falls back to numba
or Python without it).

pythonfmu imports an FMU's Python by name into the host's own sys.modules, so
every bundled module is renamed for its build: `shearer_core` becomes
`shearer_core_<digest>`, the glue package `shearer_fmi_glue_<digest>`, the slave
`coal_shearer_fmu_<digest>`, with <digest> a hash of the bundled sources and
the import statements of the copies rewritten to match. A host that imported
modules of the plain names (the project itself, or anything else so named),
or another build of the same FMU, then never lends the FMU its code
(docs/fmu.md, "Every FMU runs its own code").

The linux64 and win64 binaries are a C shim that enforces FMI 2.0's life cycle
in front of pythonfmu's library, which it renames to
binaries/<platform>/<model>_pythonfmu.so|.dll (shearer_host/shim.py). Through it the slave's fmi_* methods answer input, output
and directional derivatives (shearer_fmi_glue); the slave class declares them in
FMI_CAPABILITIES, which the build copies into the CoSimulation element
(`slave_capabilities`).
"""
from __future__ import annotations

import ast
import hashlib
import importlib
import re
import sys
import tempfile
from pathlib import Path

from shearer_core import interface

from . import layout, toolchain
from .binary_patch import patch_fmu
from .model_description import capability_attributes, complete_fmu
from .shim import install_shim
from .version import tool_version

FMU_SRC = layout.SOURCES
CORE = layout.CORE
BUILD = layout.BUILD

# FMU name -> slave script in fmu_src.
FMUS = {
    "CoalShearer": "coal_shearer_fmu.py",
    "CuttingLoad": "cutting_load_fmu.py",
    "HydraulicCylinder": "hydraulic_cylinder_fmu.py",
}
_GLUE = "shearer_fmi_glue"   # a package: one module a concern (its __init__ says which)
# a module each bundle gets, written here: the project's version, baked in for the glue's first log line
BUILD_INFO = "shearer_build_info"
# What each FMU bundles of shearer_core: exactly the modules its slave imports
# (with the glue's), named here so that a look at this table tells what a change
# rebuilds; tests/host/test_bundles.py checks it against the import statements
# and against the built FMUs. "__init__" is the package itself.
_STEPPING = ("__init__", "_kernel", "backend", "cutting", "cutting_picks", "dostep", "hydraulics", "integrator",
             "interface", "loads", "model", "params", "shim_handover", "state_bytes", "stepper", "trace_csv",
             "trajectory_check")
RUNTIME_MODULES = {"CoalShearer": _STEPPING + ("compiled",), "CuttingLoad": _STEPPING + ("cutting_cosim",),
                   "HydraulicCylinder": _STEPPING,
                   "NullShearer": _STEPPING}
# FMU name -> its table of variables in shearer_core.interface: what its
# modelDescription.xml declares (taken from the bundled copy of interface, so a
# build from a modified core describes what it runs).
_TABLES = {"CoalShearer": "VARIABLES", "CuttingLoad": "CUTTING_LOAD", "HydraulicCylinder": "HYDRAULIC_CYLINDER",
           "NullShearer": "VARIABLES"}
VARIABLES = {name: getattr(interface, table) for name, table in _TABLES.items()}
# FMUs that carry the compiled doStep, and where in resources/ (the slave looks there).
COMPILED = frozenset({"CoalShearer"})
DOSTEP_DIR = "dostep"
DOSTEP_NAME = "shearer_dostep"
_OPTIONS = dict(needsExecutionTool=False, canHandleVariableCommunicationStepSize=True,
                canGetAndSetFMUstate=True, canSerializeFMUstate=True)
DIGEST_LENGTH = 12      # hex digits of the build digest in the bundled names


def bundle_sources(script: Path, modules, core: Path = CORE) -> dict:
    """What one FMU bundles, before renaming: {top-level module name: {path in
    the bundle: source text}}; the slave, the glue, the build info, and the listed
    modules (names without .py) of the shearer_core package folder `core`."""
    return {
        script.stem: {script.name: script.read_text()},
        _GLUE: {f"{_GLUE}/{p.name}": p.read_text() for p in glue_files()},
        BUILD_INFO: {f"{BUILD_INFO}.py": build_info_source()},
        core.name: {f"{core.name}/{m}.py": (core / f"{m}.py").read_text() for m in modules},
    }


def glue_files() -> list:
    """The glue package's modules (fmu_src/shearer_fmi_glue/*.py), in name order."""
    return sorted((FMU_SRC / _GLUE).glob("*.py"))


def build_info_source() -> str:
    """The bundle's BUILD_INFO module: the tool and version that built the FMU (in the digest, so
    a new version is a new build)."""
    return (f'"""GENERATED by shearer_host.build: what built this FMU (the glue logs it). Do not edit."""\n'
            f"TOOL_VERSION = {tool_version()!r}\n")


def compile_dostep(dest: Path, targets=toolchain.FMI2_TARGETS) -> list:
    """Compile the C doStep into dest/<FMI 2.0 platform>/ for each target; returns the
    libraries made (none, with a warning, when there is no compiler: the FMU then
    runs numba or Python)."""
    from shearer_core import compiled

    made = []
    for target in targets:
        library = dest / target.fmi2 / f"{DOSTEP_NAME}{target.suffix}"
        try:
            compile_dostep_library(target, library)
        except toolchain.ToolchainUnavailable as error:
            print(f"warning: {error}: the FMU will step with numba or Python on {target.fmi2}", file=sys.stderr)
            continue
        made.append(library)
    return made


def compile_dostep_library(target, library: Path) -> Path:
    """shearer_core/_dostep.c as a library of its own for one target, exporting its API
    (compiled.API) and nothing else."""
    from shearer_core import compiled

    toolchain.compile_library(target, [compiled.SOURCE], library, include=[compiled.SOURCE.parent],
                              exports=compiled.API,
                              source_flags={compiled.SOURCE.name: ("-DSHEARER_DOSTEP_EXPORT",)})
    return Path(library)


def build_digest(sources: dict) -> str:
    """A hash of everything bundled (names and contents): equal only for identical code."""
    digest = hashlib.sha256()
    for top in sorted(sources):
        for path in sorted(sources[top]):
            digest.update(f"{path}\0{len(sources[top][path])}\0".encode())
            digest.update(sources[top][path].encode())
    return digest.hexdigest()[:DIGEST_LENGTH]


def rename_imports(source: str, names: dict, filename: str = "<bundle>") -> str:
    """`source` with every absolute import of a module in `names` (old top-level
    name -> new) rewritten to the new name; the names the code binds stay those
    it used (`import old` becomes `import new as old`). Relative imports and
    other text (docstrings, messages) are left alone."""
    tree = ast.parse(source, filename=filename)
    lines = source.splitlines(keepends=True)
    edits = []        # (line index, old line, new line), applied bottom-up
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level or node.module.split(".")[0] not in names:
                continue
            targets = [node.module]
        elif isinstance(node, ast.Import):
            targets = [a.name for a in node.names if a.name.split(".")[0] in names]
            for alias in node.names:
                if alias.name in targets and alias.asname is None and "." in alias.name:
                    raise ValueError(f"{filename}:{node.lineno}: `import {alias.name}` binds the name "
                                     f"{alias.name.split('.')[0]!r}, which the bundle renames; write "
                                     f"`from {alias.name.rsplit('.', 1)[0]} import {alias.name.rsplit('.', 1)[1]}`")
        else:
            continue
        if not targets:
            continue
        if node.lineno != node.end_lineno and isinstance(node, ast.Import):
            raise ValueError(f"{filename}:{node.lineno}: a multi-line `import` of a bundled module")
        row = node.lineno - 1
        line = lines[row]
        for target in targets:
            top = target.split(".")[0]
            new = names[top] + target[len(top):]
            if isinstance(node, ast.Import) and target == top and not _has_alias(node, top):
                new = f"{new} as {top}"
            line, count = re.subn(rf"(?<![\w.]){re.escape(target)}(?![\w.])", new, line, count=1)
            if count != 1:
                raise ValueError(f"{filename}:{node.lineno}: cannot rewrite the import of {target}")
        edits.append((row, line))
    for row, line in edits:
        lines[row] = line
    renamed = "".join(lines)
    left = [n.lineno for n in ast.walk(ast.parse(renamed)) if _imports_one_of(n, names)]
    if left:
        raise ValueError(f"{filename}: imports of bundled modules left unrenamed on lines {left}")
    return renamed


def _has_alias(node, name):
    return any(a.name == name and a.asname for a in node.names)


def _imports_one_of(node, names) -> bool:
    if isinstance(node, ast.ImportFrom):
        return not node.level and node.module.split(".")[0] in names
    return isinstance(node, ast.Import) and any(a.name.split(".")[0] in names for a in node.names)


def write_bundle(sources: dict, dest: Path) -> dict:
    """Write the renamed bundle under dest; returns {old top-level name: new}."""
    digest = build_digest(sources)
    names = {top: f"{top}_{digest}" for top in sources}
    for top, files in sources.items():
        for path, text in files.items():
            first, _, rest = path.partition("/")
            new_path = dest / (f"{names[top]}/{rest}" if rest else f"{names[top]}.py")
            new_path.parent.mkdir(parents=True, exist_ok=True)
            new_path.write_text(rename_imports(text, names, path))
    return names


def build(name: str, dest: Path = BUILD, script: Path | None = None, core: Path = CORE,
          with_dostep: bool = True) -> Path:
    """Build one FMU; returns the path of the .fmu file. script: a slave script
    outside fmu_src (e.g. bench/null_fmu), built with the same glue and patch;
    core: the shearer_core folder to bundle (tests build modified copies);
    with_dostep=False leaves the compiled doStep out (to exercise the fallback)."""
    from pythonfmu.builder import FmuBuilder

    script = FMU_SRC / FMUS[name] if script is None else Path(script)
    dest.mkdir(parents=True, exist_ok=True)
    sources = bundle_sources(script, RUNTIME_MODULES[name], Path(core))
    with tempfile.TemporaryDirectory(prefix="shearer_fmu_") as tmp:
        names = write_bundle(sources, Path(tmp))
        slave = Path(tmp) / f"{names[script.stem]}.py"
        project = [Path(tmp) / f"{new}.py" if (Path(tmp) / f"{new}.py").is_file() else Path(tmp) / new
                   for old, new in names.items() if old != script.stem]
        if name in COMPILED and with_dostep:   # found by the slave relative to its resources folder
            compile_dostep(Path(tmp) / DOSTEP_DIR)
            project.append(Path(tmp) / DOSTEP_DIR)
        try:
            fmu = Path(FmuBuilder.build_FMU(slave, dest=dest, project_files=project, **_OPTIONS))
            bundled = importlib.import_module(f"{names[Path(core).name]}.interface")
            variables = getattr(bundled, _TABLES[name])
            capabilities = slave_capabilities(getattr(importlib.import_module(names[script.stem]), fmu.stem))
        finally:
            _forget(tmp, set(names.values()))
    complete_fmu(fmu, variables, capabilities)   # units, min, exact starts, ModelStructure, capabilities
    for note in patch_fmu(fmu):
        if "made a no-op" not in note:
            print(f"warning: {fmu.name}: {note}", file=sys.stderr)
    install_shim(fmu, fmu.stem)   # FMI 2.0's life cycle in front of pythonfmu (shearer_host/shim.py)
    return fmu


# What each declared capability needs the slave class to define (the shim calls it).
CAPABILITY_METHODS = {"canInterpolateInputs": "fmi_set_input_derivatives",
                      "maxOutputDerivativeOrder": "fmi_get_output_derivatives",
                      "providesDirectionalDerivative": "fmi_get_directional_derivative"}


def slave_capabilities(cls) -> dict:
    """The slave class's FMI_CAPABILITIES ({} without), checked: ValueError unless it
    names only the attributes in model_description.CAPABILITIES with values FMI 2.0
    allows, and each one it declares (true, or an order above 0) is backed by its method."""
    capabilities = getattr(cls, "FMI_CAPABILITIES", {})
    attributes = capability_attributes(capabilities)
    for name, text in attributes.items():
        method = CAPABILITY_METHODS[name]
        if text not in ("false", "0") and not callable(getattr(cls, method, None)):
            raise ValueError(f"{cls.__name__}.FMI_CAPABILITIES declares {name}={text!r} but the class "
                             f"defines no {method}")
    return dict(capabilities)


def _forget(folder, modules):
    """Undo what pythonfmu's builder leaves in this process: the bundle folder on
    sys.path and the renamed modules it imported from there."""
    while folder in sys.path:
        sys.path.remove(folder)
    for key in [k for k in sys.modules if k.split(".")[0] in modules]:
        del sys.modules[key]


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
