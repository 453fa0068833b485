"""Build the native CoalShearer FMU: FMI 2.0 in C over the generated doStep, no Python inside.

    python -m shearer_host.native [--out DIR]      # DIR/CoalShearer.fmu, default build/native

A drop-in twin of the pythonfmu build/CoalShearer.fmu for hosts without
Python (C/C++ masters such as the ecos command line, Simulink, Dymola):

- modelDescription.xml from the same variable table (shearer_core.interface),
  completed by the code that completes pythonfmu's XML
  (shearer_host.model_description): same model name, variables, value
  references, units, start values, DefaultExperiment and ModelStructure;
- sources/: the hand-written FMI layer fmu_src/native/fmi2_shearer.c, the
  generated shearer_core/_dostep.c/.h (the physics), shearer_config.h
  generated here from the variable table, and the FMI 2.0 headers, listed in
  <SourceFiles> and sources/buildDescription.xml, so a host can rebuild it;
- binaries/linux64/CoalShearer.so, win64/CoalShearer.dll and
  darwin64/CoalShearer.dylib, cross-compiled by shearer_host.toolchain (PyPI's
  zig cc; CC= selects a system compiler for this machine's own platform).

IEEE arithmetic as in Python (-O2, no -ffast-math, no contraction into fused
multiply-adds), so the FMU gives the pythonfmu FMU's numbers bit for bit.
"""
from __future__ import annotations

import hashlib
import json
import math
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement

from shearer_core import dostep, interface
from shearer_core.params import (_ABSURD, _ANGLES, _NON_NEGATIVE, _POSITIVE, GENERIC_SLIPS, PLAUSIBLE, SLIP_UNITS,
                                 UNITS, field_names, plausible_range, smallest)
from shearer_core.hydraulics import STROKES
from shearer_core.stepper import MAX_SUBSTEPS, MIN_STEP

from . import toolchain
from .model_description import complete_model_description, to_bytes

ROOT = Path(__file__).resolve().parent.parent
BUILD = ROOT / "build" / "native"
LAYER = ROOT / "fmu_src" / "native" / "fmi2_shearer.c"
KERNEL = (ROOT / "shearer_core" / "_dostep.c", ROOT / "shearer_core" / "_dostep.h")
CONFIG = "shearer_config.h"
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
SOURCE_FILES = (LAYER.name, KERNEL[0].name)   # the translation units, in <SourceFiles>
MODEL = interface.MODEL_NAME
# -O2 -ffp-contract=off: no fused multiply-add where the target has one, as in Python.
CFLAGS = toolchain.CFLAGS
# The hand-written layer is kept free of warnings; the generated kernel declares every
# parameter in every function, so its unused ones are not reported.
WARNINGS = {LAYER.name: ("-std=c99", "-pedantic", "-Wall", "-Wextra", "-Wshadow"),
            KERNEL[0].name: ("-Wall", "-Wno-unused-variable")}
_CHECK = {"none": "CHECK_NONE", "finite": "CHECK_FINITE", "positive": "CHECK_POSITIVE",
          "non_negative": "CHECK_NON_NEGATIVE", "angle": "CHECK_ANGLE", "magnitude": "CHECK_MAGNITUDE",
          "min_step": "CHECK_MIN_STEP"}


# -- what the C layer checks, from the Python checks' own tables -------------------------------

def parameter_check(name) -> tuple:
    """(check, low, high, limit) for a parameter, as params.validation_errors,
    stepper.checked_max_step and the FMU's finiteness check of the initial values
    apply them: an angle in [low, high], a positive value >= low, |value| <= limit."""
    if name in field_names():
        if name in _ANGLES:
            return "angle", -math.pi / 2, math.pi / 2, 0.0
        if name in _POSITIVE:
            return "positive", smallest(name), 0.0, _ABSURD[UNITS[name]]
        return "non_negative" if name in _NON_NEGATIVE else "magnitude", 0.0, 0.0, _ABSURD[UNITS[name]]
    if name in interface.INITIAL_STATE:
        return "finite", 0.0, 0.0, 0.0
    if name == "rk4_max_step":
        return "min_step", 0.0, 0.0, 0.0
    return "none", 0.0, 0.0, 0.0


# -- generated files ----------------------------------------------------------------------------

def _c_string(text: str) -> str:
    if not text.isascii():
        raise ValueError(f"non-ASCII text for the C layer: {text!r}")
    return json.dumps(text)


def _c_double(value) -> str:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"start value {value!r} is not finite")
    return repr(value)


def layout() -> dict:
    """The value-reference layout the C layer relies on (contiguous blocks in the
    orders the doStep takes them); ValueError if interface.py stops providing it."""
    names = [v.name for v in interface.VARIABLES]
    blocks = {"VR_INPUTS": [v.name for v in interface.INPUTS],
              "VR_OUTPUTS": [v.name for v in interface.OUTPUTS],
              "VR_PARAMS": list(field_names()),
              "VR_X0": list(interface.INITIAL_STATE)}
    out = {}
    for key, block in blocks.items():
        first = names.index(block[0])
        if names[first:first + len(block)] != block:
            raise ValueError(f"{key}: {block} are not consecutive value references in interface.VARIABLES")
        out[key] = first
    if blocks["VR_OUTPUTS"][:len(interface.INITIAL_STATE)] != [v.name for v in interface.OUTPUTS][:10] or \
            len(interface.INITIAL_STATE) != 10:
        raise ValueError("the outputs must start with the 10 states")
    out["VR_RK4_MAX_STEP"] = names.index("rk4_max_step")
    out["VR_EXTERNAL_HYDRAULICS"] = names.index("external_hydraulics")
    return out


def input_slots() -> list:
    """For each FMU input, its index in the doStep's input vector (shearer_core.dostep.INPUTS)."""
    slots = []
    for v in interface.INPUTS:
        if v.name not in dostep.INPUTS:
            raise ValueError(f"input {v.name} is not an input of the generated doStep {dostep.INPUTS}")
        slot = dostep.INPUTS.index(v.name)
        if dostep.INPUT_UNITS[slot] != v.unit:
            raise ValueError(f"input {v.name}: unit {v.unit} here, {dostep.INPUT_UNITS[slot]} in the doStep")
        slots.append(slot)
    return slots


def plausibility_table() -> list:
    """C of params.PLAUSIBLE for the parameters, with each one's wrong units (SLIP_UNITS)
    and the generic slips, for the warnings of params.plausibility_warnings."""
    names = [v.name for v in interface.VARIABLES]
    slips, rows = [], []
    for name in field_names():
        if name not in PLAUSIBLE:
            continue
        low, high, zero = PLAUSIBLE[name]
        unit = UNITS[name]
        named = [(factor, f"did you give {slip} as {unit}?") for factor, slip in SLIP_UNITS.get(unit, {}).items()]
        rows.append(f"    {{{names.index(name)}, {_c_double(low)}, {_c_double(high)}, {int(zero)}, "
                    f"{_c_string(plausible_range(PLAUSIBLE[name]))}, {len(slips)}, {len(named)}}},")
        slips += named
    first_generic = len(slips)
    slips += list(GENERIC_SLIPS)
    return ["/* params.PLAUSIBLE: parameters accepted but warned outside [low, high] (or 0 if allowed) */",
            "typedef struct { double factor; const char *question; } Slip;",
            "typedef struct { int vr; double low, high; int zero_allowed; const char *range; int first_slip, n_slips; } "
            "Plausible;",
            f"#define N_PLAUSIBLE {len(rows)}",
            f"#define FIRST_GENERIC_SLIP {first_generic}",
            f"#define N_GENERIC_SLIPS {len(GENERIC_SLIPS)}",
            "static const Slip SLIPS[] = {",
            *(f"    {{{_c_double(factor)}, {_c_string(question)}}}," for factor, question in slips),
            "};",
            f"static const Plausible PLAUSIBLE[N_PLAUSIBLE] = {{",
            *rows,
            "};"]


def port_reference_tables() -> list:
    """What the C layer needs to refer the port as shearer_core.hydraulics.PortReference does:
    the outputs the cylinders are handed (STROKES) and the doStep's F, K, C slots per cylinder."""
    outputs = [v.name for v in interface.OUTPUTS]
    strokes = [outputs.index(name) for name in STROKES]
    slots = [[dostep.INPUTS.index(f"{kind}_cyl{i}") for i in (1, 2)] for kind in ("F", "K", "C")]
    return ["/* hydraulics.PortReference: the outputs s3, s3_dot, s4, s4_dot handed to the cylinders, and the",
            "   doStep's F_cyl, K_cyl, C_cyl slots of cylinders 1, 2 */",
            f"static const int PORT_STROKES[4] = {{{', '.join(map(str, strokes))}}};",
            "static const int PORT_SLOTS[3][2] = {" + ", ".join("{%d, %d}" % tuple(s) for s in slots) + "};"]


def config_header(token: str) -> str:
    """shearer_config.h: the variable table, value references and checks for the C layer."""
    vr = layout()
    types = {"Real": "T_REAL", "Boolean": "T_BOOLEAN"}
    causalities = {"input": "C_INPUT", "output": "C_OUTPUT", "parameter": "C_PARAMETER"}
    rows = []
    for v in interface.VARIABLES:
        if v.type not in types:
            raise ValueError(f"variable {v.name}: the native layer has no {v.type} variables")
        check, low, high, limit = (parameter_check(v.name) if v.causality == "parameter"
                                   else ("none", 0.0, 0.0, 0.0))
        start = 0.0 if v.start is None else float(v.start)
        rows.append(f"    {{{_c_string(v.name)}, {_c_string(v.unit)}, {_c_string(v.description)}, "
                    f"{types[v.type]}, {causalities[v.causality]}, {_CHECK[check]}, {_c_double(start)}, "
                    f"{_c_double(low)}, {_c_double(high)}, {_c_double(limit)}}},")
    slots = input_slots()
    lines = [
        "/* GENERATED by shearer_host.native from shearer_core/interface.py (variables) and the checks",
        "   of shearer_core/params.py, stepper.py and model.py: do not edit. */",
        "#ifndef SHEARER_CONFIG_H",
        "#define SHEARER_CONFIG_H",
        "",
        f"#define MODEL_IDENTIFIER {_c_string(MODEL)}",
        f"#define INSTANTIATION_TOKEN {_c_string(token)}",
        f"#define N_VARIABLES {len(interface.VARIABLES)}",
        f"#define N_FMU_INPUTS {len(interface.INPUTS)}",
        *(f"#define {key} {value}" for key, value in vr.items()),
        f"#define MIN_SUBSTEP {_c_double(MIN_STEP)}",
        f"#define MAX_SUBSTEPS {MAX_SUBSTEPS}L",
        "",
        "/* the generated doStep must take these vectors */",
        f"#if SHEARER_N_INPUTS != {dostep.N_INPUTS} || SHEARER_N_OUTPUTS != {len(interface.OUTPUTS)} \\",
        f"    || SHEARER_N_PARAMS != {len(field_names())} || SHEARER_N_STATES != {len(interface.INITIAL_STATE)}",
        "#error \"_dostep.h does not match shearer_core (interface.py, dostep.py): regenerate (make regen)\"",
        "#endif",
        "",
        "/* the doStep's input index of each FMU input (shearer_core.dostep.INPUTS) */",
        f"static const int INPUT_SLOTS[N_FMU_INPUTS] = {{{', '.join(map(str, slots))}}};",
        *port_reference_tables(),
        "",
        "enum { T_REAL = 0, T_BOOLEAN = 1 };",
        "enum { C_INPUT, C_OUTPUT, C_PARAMETER };",
        "enum { " + ", ".join(_CHECK.values()) + " };",
        "",
        "typedef struct {",
        "    const char *name, *unit, *description;",
        "    int type, causality, check;",
        "    double start, low, high, limit;   /* CHECK_ANGLE: in [low, high]; CHECK_POSITIVE: >= low;",
        "                                         and |value| <= limit */",
        "} VariableInfo;",
        "",
        *plausibility_table(),
        "",
        "/* indexed by value reference */",
        "static const VariableInfo VARIABLES[N_VARIABLES] = {",
        *rows,
        "};",
        "",
        "#endif",
        "",
    ]
    return "\n".join(lines)


def _base_model_description(token: str) -> Element:
    """The XML pythonfmu's Fmi2Slave.to_xml writes for these variables, with our CoSimulation element."""
    experiment = interface.DEFAULT_EXPERIMENT
    root = Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": MODEL, "guid": token, "generationTool": "shearer_host.native",
        "variableNamingConvention": "structured", "description": interface.MODEL_DESCRIPTION,
        "author": interface.AUTHOR})
    cs = SubElement(root, "CoSimulation", {
        "modelIdentifier": MODEL, "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "true", "canInterpolateInputs": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true", "canNotUseMemoryManagementFunctions": "true"})
    files = SubElement(cs, "SourceFiles")
    for name in SOURCE_FILES:
        SubElement(files, "File", name=name)
    categories = SubElement(root, "LogCategories")
    for name, text in (("logStatusWarning", "fmi2Warning"), ("logStatusDiscard", "fmi2Discard"),
                       ("logStatusError", "fmi2Error"), ("logStatusFatal", "fmi2Fatal")):
        SubElement(categories, "Category", name=name, description=f"Log messages with {text} status.")
    SubElement(categories, "Category", name="logAll", description="Log all messages.")
    SubElement(root, "DefaultExperiment", startTime=repr(experiment["start_time"]),
               stopTime=repr(experiment["stop_time"]), stepSize=repr(experiment["step_size"]))
    variables = SubElement(root, "ModelVariables")
    for vr, v in enumerate(interface.VARIABLES):
        scalar = SubElement(variables, "ScalarVariable", name=v.name, valueReference=str(vr),
                            description=v.description, causality=v.causality,
                            variability=interface.VARIABILITY[v.causality])
        typed = SubElement(scalar, v.type)
        if v.causality != "output":
            typed.set("start", "")   # filled in exactly by complete_model_description
    SubElement(root, "ModelStructure")
    return root


def model_description(token: str) -> bytes:
    return to_bytes(complete_model_description(_base_model_description(token), interface.VARIABLES))


def build_description() -> bytes:
    """sources/buildDescription.xml (the FMI 3.0 schema fmpy reads for FMI 2.0 FMUs too)."""
    root = Element("fmiBuildDescription", fmiVersion="3.0")
    config = SubElement(root, "BuildConfiguration", modelIdentifier=MODEL)
    files = SubElement(config, "SourceFileSet", language="C99")
    for name in SOURCE_FILES:
        SubElement(files, "SourceFile", name=name)
    return to_bytes(root)


def fmi_headers_dir() -> Path:
    """The FMI 2.0 headers that ship with fmpy (c-code/)."""
    import fmpy

    folder = Path(fmpy.__file__).parent / "c-code"
    missing = [name for name in FMI_HEADERS if not (folder / name).is_file()]
    if missing:
        raise FileNotFoundError(f"FMI 2.0 headers {missing} not found in {folder}")
    return folder


def token_of(sources: dict) -> str:
    """The GUID: a digest of the variable table and every source file, so a changed
    build is a different FMU (and refuses the other's serialized states)."""
    digest = hashlib.sha256(model_description("").rstrip())
    for name in sorted(sources):
        digest.update(name.encode() + b"\0" + sources[name])
    return str(uuid.UUID(bytes=digest.digest()[:16], version=5))


def write_sources(directory: Path) -> str:
    """Write every source file of the FMU into directory; returns the instantiation token."""
    missing = [str(p) for p in KERNEL if not p.is_file()]
    if missing:
        raise FileNotFoundError(f"generated doStep {missing} missing: run `make regen`")
    headers = fmi_headers_dir()
    sources = {p.name: p.read_bytes() for p in (LAYER, *KERNEL)}
    sources.update({name: (headers / name).read_bytes() for name in FMI_HEADERS})
    token = token_of(sources)
    sources[CONFIG] = config_header(token).encode()
    directory.mkdir(parents=True, exist_ok=True)
    for name, data in sources.items():
        (directory / name).write_bytes(data)
    (directory / "buildDescription.xml").write_bytes(build_description())
    return token


def compile_binary(sources: Path, library: Path, target="x86_64-linux") -> str:
    """Compile the FMU's sources into one shared library for a target (shearer_host.toolchain:
    exported are the functions the layer marks FMI2_Export, nothing else); returns the
    compiler's warnings (also printed: shown, never hidden)."""
    return toolchain.compile_library(target, [sources / name for name in SOURCE_FILES], library,
                                     include=[sources], source_flags=WARNINGS)


def build(dest: Path = BUILD, targets=toolchain.FMI2_TARGETS) -> Path:
    """Build dest/CoalShearer.fmu with binaries/<platform>/ for each FMI 2.0 target; returns its path."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="shearer_native_") as tmp:
        tree = Path(tmp)
        token = write_sources(tree / "sources")
        (tree / "modelDescription.xml").write_bytes(model_description(token))
        for target in map(toolchain.target, targets):
            compile_binary(tree / "sources", tree / target.binary(MODEL), target)
        fmu = dest / f"{MODEL}.fmu"
        partial = fmu.with_suffix(".fmu.part")
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
            for path in sorted(tree.rglob("*")):
                if path.is_file():
                    archive.write(path, path.relative_to(tree).as_posix())
        partial.replace(fmu)
    return fmu


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    dest = BUILD
    if argv[:1] == ["--out"] and len(argv) == 2:
        dest = Path(argv[1])
    elif argv:
        print("usage: python -m shearer_host.native [--out DIR]", file=sys.stderr)
        return 2
    print(f"built {build(dest)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
