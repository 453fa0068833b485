"""The native CoalShearer FMU against its pythonfmu twin, and on its own as a C library.

tests/test_fmu.py runs the FMI suite on both builds; here: the two model
descriptions agree, the binary holds no Python, the numbers equal the pythonfmu
FMU's bit for bit (the paper's case, every input and the external port), the C
parameter checks make the same decisions as params.validation_errors, a C host
(tests/native_host.c) survives every bad call (also under valgrind), and a
rebuild from sources/ alone gives the same numbers.
"""
from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path
from types import SimpleNamespace
from xml.etree import ElementTree

import numpy as np
import pytest

from cosim_tools import fmpy_input_run
from fmu_tools import run_script
from system_tools import require_tool
from shearer_core.interface import INITIAL_STATE, INPUTS, OUTPUTS, PARAMETERS, VARIABLES
from shearer_core.params import (NOT_FINITE, PlausibilityWarning, ShearerParams, field_names,
                                 plausibility_warnings, rules_problem, validation_errors)
from shearer_core.stepper import HeldInputStepper
from shearer_host import native, toolchain

HERE = Path(__file__).resolve().parent
OUTPUT_NAMES = [v.name for v in OUTPUTS]


def _xml(fmu):
    with zipfile.ZipFile(fmu) as archive:
        return ElementTree.fromstring(archive.read("modelDescription.xml"))


def _extract(fmu, directory):
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(directory)
    return Path(directory)


# -- a drop-in twin ------------------------------------------------------------------------------

def test_model_description_declares_what_the_pythonfmu_one_declares(native_shearer_fmu, coal_shearer_fmu):
    """The pythonfmu FMU's variables come first with the same value references and attributes
    (the states add their nominal), then the state derivatives; the same CoSimulation element;
    ModelStructure lists the same outputs and initial unknowns (its dependencies, from the
    Jacobian, and the Derivatives for Model Exchange: tests/fmu/test_native_me.py)."""
    ours, theirs = _xml(native_shearer_fmu), _xml(coal_shearer_fmu)
    for key in ("fmiVersion", "modelName", "description", "author", "variableNamingConvention"):
        assert ours.get(key) == theirs.get(key), key
    for tag in ("DefaultExperiment", "LogCategories"):
        assert ElementTree.tostring(ours.find(tag)) == ElementTree.tostring(theirs.find(tag)), tag
    their_units = {u.get("name"): ElementTree.tostring(u) for u in theirs.find("UnitDefinitions")}
    our_units = {u.get("name"): ElementTree.tostring(u) for u in ours.find("UnitDefinitions")}
    assert {n: our_units[n] for n in their_units} == their_units
    cs_ours, cs_theirs = ours.find("CoSimulation"), theirs.find("CoSimulation")
    assert {k: v for k, v in cs_ours.attrib.items() if k != "providesDirectionalDerivative"} == cs_theirs.attrib
    assert [f.get("name") for f in cs_ours.find("SourceFiles")] == list(native.source_files())
    ours_vars, theirs_vars = list(ours.find("ModelVariables")), list(theirs.find("ModelVariables"))
    assert len(theirs_vars) == len(VARIABLES) and len(ours_vars) == len(VARIABLES) + len(native.STATES)
    for vr, (a, b, v) in enumerate(zip(ours_vars, theirs_vars, VARIABLES)):
        # the value reference is the position in interface.VARIABLES in both
        assert a.attrib == b.attrib and a.get("valueReference") == str(vr) and a.get("name") == v.name
        ours_typed = [(c.tag, {k: x for k, x in c.attrib.items() if k != "nominal"}) for c in a]
        assert ours_typed == [(c.tag, c.attrib) for c in b], v.name
        assert (a[0].get("nominal") is not None) == (v.name in native.STATES), v.name
        if v.start is not None and v.type == "Real":   # exact, not pythonfmu's 16 digits
            assert float(a.find("Real").get("start")) == v.start, v.name
    for tag in ("Outputs", "InitialUnknowns"):
        indices = lambda root: [u.get("index") for u in root.find("ModelStructure").find(tag)]
        assert indices(ours)[:len(indices(theirs))] == indices(theirs), tag
    assert ours.get("guid") != theirs.get("guid")


def test_the_fmu_holds_no_python_and_all_its_sources(native_shearer_fmu, tmp_path):
    unzipped = _extract(native_shearer_fmu, tmp_path)
    files = sorted(p.relative_to(unzipped).as_posix() for p in unzipped.rglob("*") if p.is_file())
    assert not [f for f in files if f.endswith((".py", ".pyc")) or f.startswith("resources/")]
    assert {f"sources/{n}" for n in native.source_files()} | {"sources/shearer_config.h"} <= set(files)
    # what each binary exports and imports (libc/libm only, no Python): tests/fmu/test_binaries.py


def _expanded(path: Path, folders) -> str:
    """A C file's text with its #include "..." of the build's own files expanded (as the compiler sees it)."""
    lines = []
    for line in path.read_text().splitlines():
        included = re.match(r'#include "([^"]+)"', line)
        found = [folder / included.group(1) for folder in folders
                 if included and (folder / included.group(1)).is_file()]
        lines += _expanded(found[0], folders).splitlines() if found else [line]
    return "\n".join(lines)


def test_one_generated_translation_unit_holds_the_libm_and_the_kernel_once():
    """Issue 27 item 2: the native FMU compiles the printed sin/cos and the kernel once (_jacobian.c
    includes _dostep.c), for both FMI versions' lists of translation units. Of the libm, the kernel's
    sincos and what it calls (the rest would be unused static functions: a C warning)."""
    from shearer_codegen import libm

    folders = [native.NATIVE_SRC, native.KERNEL[0].parent]
    assert len(libm.reachable({libm.SINCOS})) >= 6
    names = (*libm.reachable({libm.SINCOS}), "accelerations_into", "observables_into", "port_forces_into",
             "effective_params")
    for units in (native.source_files(2), native.source_files(3)):
        text = "\n".join(_expanded(next(f / name for f in folders if (f / name).is_file()), folders)
                         for name in units)
        for name in names:
            definitions = re.findall(rf"^static \w+(?: \w+)? {name}\(", text, re.M)
            assert len(definitions) == 1, (units, name, len(definitions))


@pytest.mark.parametrize("target", list(toolchain.TARGETS))
def test_the_fmi_layer_compiles_without_a_warning(native_shearer_fmu, tmp_path, target):
    """The hand-written C (the instance layer, the FMI 2.0 front), with the strict warnings it is
    built with, as errors, for every target."""
    sources = _extract(native_shearer_fmu, tmp_path) / "sources"
    for name in native.hand_written():
        done = subprocess.run([*toolchain.compiler(target), *native.CFLAGS, *native.WARNINGS[name],
                               "-Werror", f"-I{sources}", "-c", str(sources / name),
                               "-o", str(tmp_path / "layer.o")], capture_output=True, text=True)
        assert done.returncode == 0 and not done.stderr, name + ": " + done.stderr


# -- the same numbers --------------------------------------------------------------------------

def test_paper_case_equals_the_pythonfmu_fmu(native_shearer_fmu, coal_shearer_fmu):
    """2 s of the paper's case at 1 ms through fmpy, each FMU in its own process."""
    runs = [fmpy_input_run(fmu, "HarmonicLoads()", 2.0, 1e-3) for fmu in (native_shearer_fmu, coal_shearer_fmu)]
    ours, theirs = ({k: np.asarray(v) for k, v in run.items()} for run in runs)
    assert set(ours) == set(theirs) and len(ours["time"]) == 2001
    for name in theirs:
        amplitude = np.max(np.abs(theirs[name]))
        assert np.max(np.abs(ours[name] - theirs[name])) <= 1e-12 * amplitude, name
        assert np.array_equal(ours[name], theirs[name]), name   # in fact bit for bit
    assert np.max(np.abs(theirs["phi1"])) > 1e-4


def _every_path_script(id):
    """Every input non-zero (drum loads and the external cylinder port), parameters
    off their defaults, variable step sizes; outputs read in initialization mode too."""
    start = {"alpha2": math.radians(40), "k1": 4.5e6, "c2": 1.2e4, "rho": 900.0, "phi1_0": 0.004,
             "u_dot0": 0.01, "rk4_max_step": 4e-4}
    start.update({n: 1e5 if n[0] == "k" else 1e3 for n in ("k5", "k6", "c5", "c6") if n in field_names()})
    inputs = []
    for i in range(120):
        inputs.append({v.name: (500.0 + 40.0 * j) * math.sin(0.07 * i + j) + (1e5 if v.name.startswith("K") else 0)
                       for j, v in enumerate(INPUTS)})
    steps = [1e-3, 2.5e-3, 7e-4] * 40
    return ([{"op": "instantiate", "id": id}, {"op": "set_real", "id": id, "values": start},
             {"op": "set_boolean", "id": id, "values": {"external_hydraulics": True}},
             {"op": "set_real", "id": id, "values": inputs[0]},
             {"op": "enter_init", "id": id}, {"op": "get", "id": id, "names": OUTPUT_NAMES},
             {"op": "exit_init", "id": id}, {"op": "get", "id": id, "names": OUTPUT_NAMES},
             {"op": "run", "id": id, "t": 0.0, "steps": steps, "inputs_per_step": inputs,
              "record": OUTPUT_NAMES}])


def test_every_input_and_the_external_port_equal_the_pythonfmu_fmu(native_shearer_fmu, coal_shearer_fmu):
    ours, theirs = (run_script(fmu, _every_path_script("a")) for fmu in (native_shearer_fmu, coal_shearer_fmu))
    assert [r["status"] for r in ours] == [r["status"] for r in theirs] == [0] * len(ours)
    assert ours[5]["values"] == theirs[5]["values"]         # during initialization mode
    assert ours[7]["values"] == theirs[7]["values"]         # after it
    a, b = np.array(ours[-1]["rows"]), np.array(theirs[-1]["rows"])
    assert np.array_equal(a, b)
    hyd = OUTPUT_NAMES.index("F_hyd1")
    assert np.all(b[:, hyd] != 0.0) and np.max(np.abs(b[:, 0])) > 0.0   # the port was used, it moved


# -- the C checks make Python's decisions -------------------------------------------------------

def _candidates(name, default):
    if name == "rk4_max_step":
        return [1e-12, math.nextafter(1e-12, 0), 0.0, -1e-3, 1e-320, float("nan"), float("inf"), 10.0]
    values = [-1.0, 0.0, 1e-300, 0.5 * default, 2.0 * default, float("nan"), float("inf"), -float("inf"),
              0.1, 1e3, 1e6 + 1, 1e7 + 1, 1e10 + 1, 1e12 + 1, 1e30, math.pi / 2, -math.pi / 2,
              math.nextafter(math.pi / 2, 9), math.nextafter(-math.pi / 2, -9)]
    return [v for v in values if v != default]


def _python_refuses(values) -> str | None:
    """What the pythonfmu CoalShearer's exitInitializationMode does with these values:
    its own checks (validation_errors, finite initial values, checked_max_step, the
    initial state's bounds), through HeldInputStepper as the slave builds it."""
    errors = validation_errors(SimpleNamespace(**{n: values[n] for n in field_names()}))
    if errors:
        return errors[0]
    x0 = [values[n] for n in INITIAL_STATE]
    for name in INITIAL_STATE:   # as coal_shearer_fmu checks them
        if rules_problem((NOT_FINITE,), name, values[name]):
            return rules_problem((NOT_FINITE,), name, values[name])
    try:
        with warnings.catch_warnings():   # plausibility is a warning, not a refusal
            warnings.simplefilter("ignore", PlausibilityWarning)
            HeldInputStepper(ShearerParams(**{n: values[n] for n in field_names()}), x0, values["rk4_max_step"],
                             backend="python")
    except Exception as error:   # the slave turns any exception into a failed initialization
        return f"{type(error).__name__}: {error}"
    return None


def test_parameter_checks_decide_as_the_python_checks(native_shearer_fmu):
    """Every parameter at values around each of its bounds: the native FMU's
    initialization fails exactly when the Python checks refuse, and says the Python's
    message word for word when it is the parameter itself (not the initial state it leads
    to) that is wrong;
    when it succeeds, it warns (fmi2Warning) exactly what params.plausibility_warnings says."""
    defaults = {v.name: v.start for v in PARAMETERS}
    cases, ops = [], []
    for name in [n for n, v in defaults.items() if isinstance(v, float)]:
        for value in _candidates(name, defaults[name]):
            why = _python_refuses(defaults | {name: value})
            id = f"{name}={value!r}"
            cases.append((id, name, value, why))
            ops += [{"op": "instantiate", "id": id, "logging": False},
                    {"op": "set_real", "id": id, "values": {name: value}}, {"op": "init", "id": id},
                    {"op": "terminate", "id": id}]
    results = run_script(native_shearer_fmu, ops)
    disagreements, warned_cases = [], 0
    for k, (id, name, value, why) in enumerate(cases):
        init = results[4 * k + 2]
        log = " ".join(entry["message"] for entry in init["log"])
        words = why and why.removeprefix("ValueError: ")
        # a parameter's own problem: the Python's message, word for word (else the state it leads to)
        named = why is None or not words.startswith("parameter") or f"initialization failed: {words}" in log
        if (init["status"] != 0) != (why is not None) or not named:
            disagreements.append((id, why, init["status"], log))
        elif why is None:   # accepted: the plausibility warnings are Python's, word for word
            expected = plausibility_warnings({n: (value if n == name else defaults[n]) for n in field_names()})
            warned = [entry["message"] for entry in init["log"] if entry["status"] == 1]
            if warned != expected or init["returned"] != (1 if expected else 0):
                disagreements.append((id, expected, init["returned"], warned))
            warned_cases += bool(expected)
    assert not disagreements
    assert warned_cases > 2 * len(field_names())   # many unit slips said
    refused = [why for *_, why in cases if why]
    assert len(refused) > 4 * len(field_names())
    assert any(why.removeprefix("ValueError: ").startswith("initial") for why in refused)


def test_refused_steps_are_explained_in_the_pythonfmu_fmus_words(native_shearer_fmu, coal_shearer_fmu):
    """Step size, time, substep count, inputs, fixed parameters: the native FMU fills the
    Python's templates (generated into shearer_config.h) with the same numbers, word for word."""
    steps = [(0.0, math.nan), (0.0, -1e-3), (0.1 + 0.2, 1e-3), (0.0, 1e300), (0.0, 1.7976931348623157e308)]
    inputs = [("f1", math.nan), ("f3", -math.inf), ("f2", 1e13), ("f4", 2.0000000000000004e12), ("f1", 1e15)]
    # a refused step leaves the instance stepFailed (FMI 2.0): each one is followed by a restore
    restore = {"op": "set_state", "id": "a", "slot": "start"}
    ops = [{"op": "instantiate", "id": "a"}, {"op": "init", "id": "a"}, {"op": "get_state", "id": "a", "slot": "start"}]
    for t, h in steps:
        ops += [{"op": "step", "id": "a", "t": t, "h": h}, restore]
    for name, value in inputs:
        ops += [{"op": "set_real", "id": "a", "values": {name: value}},
                {"op": "step", "id": "a", "t": 0.0, "h": 1e-3}, restore]
    ops += [{"op": "set_real", "id": "a", "values": {"k1": 0.1 + 0.2}},   # fixed parameters set late
            {"op": "set_boolean", "id": "a", "values": {"external_hydraulics": True}}]
    said = {}
    for build, fmu in (("native", native_shearer_fmu), ("pythonfmu", coal_shearer_fmu)):
        results = run_script(fmu, ops)
        said[build] = [" ".join(entry["message"] for entry in result["log"] if entry["status"] >= 2)
                       for result in results if result.get("log") is not None and result is not results[1]]
        said[build] = [words for words in said[build] if words]
    assert len(said["native"]) == len(steps) + len(inputs) + 2
    assert said["native"] == said["pythonfmu"]
    assert "t = 0.30000000000000004 s, but" in said["native"][2] and "1.7976931348623157e+308 s" in said["native"][4]


# -- a C host, and valgrind ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def c_host(native_shearer_fmu, tmp_path_factory):
    """tests/native_host.c compiled against the FMU's own sources/; (host, binary)."""
    unzipped = _extract(native_shearer_fmu, tmp_path_factory.mktemp("native_host"))
    host = unzipped / "native_host"
    subprocess.run([*toolchain.compiler(toolchain.native_target()), "-O1", "-g", "-Wall", "-Wextra", "-Werror", f"-I{unzipped / 'sources'}",
                    str(HERE / "native_host.c"), "-ldl", "-lm", "-o", str(host)], check=True)
    return host, unzipped / "binaries" / "linux64" / "CoalShearer.so"


def _summary(done):
    tail = done.stdout.strip().splitlines()[-1]
    passed, failed = (int(part.split()[0]) for part in tail.split(","))
    return passed, failed


def test_a_c_host_survives_every_bad_call(c_host):
    host, binary = c_host
    done = subprocess.run([str(host), str(binary)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    passed, failed = _summary(done)
    assert failed == 0 and passed > 1000


def test_a_c_host_that_traps_floating_point_exceptions_runs_every_call(c_host):
    """The whole C-host suite (NaN, infinite and near-DBL_MAX parameters and inputs, a step
    that diverges to inf and NaN) with FE_INVALID, FE_DIVBYZERO and FE_OVERFLOW trapped:
    a SIGFPE would end the host with -8."""
    host, binary = c_host
    done = subprocess.run([str(host), str(binary), "--trap"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"exit {done.returncode}\n" + done.stdout[-3000:] + done.stderr[-2000:]
    passed, failed = _summary(done)
    assert failed == 0 and passed > 5000


SANITIZERS = ("-fsanitize=address,undefined,float-divide-by-zero", "-fno-sanitize-recover=all",
              "-fno-omit-frame-pointer")


def _sanitizer_runtime_missing(cc, directory) -> str | None:
    """Why gcc cannot build and run a sanitized program here, or None."""
    probe = directory / "probe.c"
    probe.write_text("int main(void) { return 0; }\n")
    done = subprocess.run([cc, *SANITIZERS, str(probe), "-o", str(directory / "probe")], capture_output=True,
                          text=True)
    if done.returncode != 0:
        return f"{cc} cannot link the sanitizer runtimes (libasan, libubsan): {done.stderr.strip()[-300:]}"
    if subprocess.run([str(directory / "probe")], capture_output=True).returncode != 0:
        return "a program built with the sanitizers does not run here"
    return None


def test_the_c_host_suite_is_clean_under_address_undefined_and_divide_by_zero_sanitizers(native_shearer_fmu,
                                                                                        tmp_path):
    """The FMU's sources and the C host built with gcc's sanitizers: no invalid access, no
    undefined behaviour, no float division by zero (the old initial check computed H / n = 0/0)."""
    cc = shutil.which("gcc")
    if cc is None:
        pytest.skip("gcc not installed: the sanitizer build needs gcc")
    why = _sanitizer_runtime_missing(cc, tmp_path)
    if why:
        pytest.skip(why)
    sources = _extract(native_shearer_fmu, tmp_path / "fmu") / "sources"
    binary, host = tmp_path / "sanitized.so", tmp_path / "sanitized_host"
    subprocess.run([cc, "-O1", "-g", *SANITIZERS, *native.CFLAGS, "-fPIC", "-fvisibility=hidden", f"-I{sources}", "-shared",
                    *(str(sources / name) for name in native.source_files()), "-lm", "-o", str(binary)], check=True)
    subprocess.run([cc, "-O1", "-g", *SANITIZERS, f"-I{sources}", str(HERE / "native_host.c"), "-ldl", "-lm",
                    "-o", str(host)], check=True)
    done = subprocess.run([str(host), str(binary)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert _summary(done)[1] == 0 and "runtime error" not in done.stderr and "Sanitizer" not in done.stderr


@pytest.mark.valgrind
def test_valgrind_memcheck_is_clean(c_host):
    """The same C host under valgrind: no invalid access, no uninitialised value used, no leak."""
    require_tool("valgrind", "the C host's memory is checked by its own run only")
    host, binary = c_host
    done = subprocess.run(["valgrind", "-q", "--error-exitcode=99", "--leak-check=full",
                           "--errors-for-leak-kinds=definite,indirect", str(host), str(binary)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert _summary(done)[1] == 0 and "==" not in done.stderr   # valgrind reports as ==pid==


# -- the layer's layout guard ------------------------------------------------------------------

def test_the_layout_guard_fires_when_the_outputs_do_not_start_with_the_states(monkeypatch):
    """The layer hands outputs 0..9 to the doStep as its state: another order must stop the build."""
    assert native.layout()["VR_OUTPUTS"] == [v.name for v in VARIABLES].index("u")
    swapped = list(OUTPUTS)
    swapped[0], swapped[1] = swapped[1], swapped[0]
    monkeypatch.setattr(native.interface, "OUTPUTS", swapped)
    monkeypatch.setattr(native.interface, "VARIABLES",
                        [swapped[OUTPUTS.index(v)] if v in OUTPUTS else v for v in VARIABLES])
    with pytest.raises(ValueError, match="the outputs must start with the 10 states"):
        native.layout()


def test_a_template_the_c_layer_could_not_fill_stops_the_build():
    """Every message reaches the C as the Python's template: one with a field the layer does
    not fill, or a format it would not apply, is refused when shearer_config.h is written."""
    assert native._c_template("input {name} = {value}", {"name", "value"}) == '"input {name} = {value}"'
    for template in ("input {name} = {speed}", "bound {low:.3f}", "value {value!r}", "brace }} here"):
        with pytest.raises(ValueError, match="template"):
            native._c_template(template, {"name", "value", "low:g"})
    assert "RULE_MESSAGES" in native.config_header("token")


# -- rebuilt by a host from sources/ alone ------------------------------------------------------

def test_fmpy_rebuilds_the_binary_from_sources_with_the_same_numbers(native_shearer_fmu, tmp_path, monkeypatch):
    """fmpy.build (CMake, as `fmpy compile`) from sources/ and the FMU's build description,
    without our build script: the rebuilt FMU runs the same numbers."""
    from fmpy.build import build_platform_binary

    # the cmake of the `cmake` wheel (an fmpy dependency) when there is no system one
    monkeypatch.setenv("PATH", f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    unzipped = _extract(native_shearer_fmu, tmp_path / "unzipped")
    shutil.rmtree(unzipped / "binaries")
    (tmp_path / "cmake").mkdir()
    build_platform_binary(unzipped, build_dir=tmp_path / "cmake")
    assert (unzipped / "binaries" / "linux64" / "CoalShearer.so").is_file()
    rebuilt = tmp_path / "rebuilt" / "CoalShearer.fmu"
    rebuilt.parent.mkdir()
    with zipfile.ZipFile(rebuilt, "w") as archive:
        for path in unzipped.rglob("*"):
            if path.is_file():
                archive.write(path, path.relative_to(unzipped).as_posix())
    ours, original = (fmpy_input_run(fmu, "HarmonicLoads()", 0.5, 1e-3) for fmu in (rebuilt, native_shearer_fmu))
    for name in original:
        assert np.array_equal(ours[name], original[name]), name
    assert max(abs(v) for v in original["phi1"]) > 0.0


def _random_calls(seed, n=400):
    """FMI calls in random order with random, often absurd, arguments."""
    rng = np.random.default_rng(seed)
    settable = [v.name for v in VARIABLES if v.causality != "output" and v.type == "Real"]
    values = [float("nan"), float("inf"), -float("inf"), 0.0, -1.0, 1e300, -1e-300, 1e12 + 1, 2e-3, 0.3]
    ops, saved, t = [{"op": "instantiate", "id": "a"}], False, 0.0
    for _ in range(n):
        kind = rng.integers(12)
        if kind < 3:
            names = rng.choice(settable, size=rng.integers(1, 5), replace=False)
            ops.append({"op": "set_real", "id": "a", "values": {str(k): float(rng.choice(values)) for k in names}})
        elif kind == 3:
            ops.append({"op": "set_boolean", "id": "a", "values": {"external_hydraulics": bool(rng.integers(2))}})
        elif kind == 4:
            ops.append({"op": ("enter_init", "exit_init", "init")[rng.integers(3)], "id": "a"})
        elif kind < 8:
            h = float(rng.choice([1e-3, 1e-3, 2.5e-3, 0.0, -1e-3, float("nan"), 1e9, 0.05]))
            ops.append({"op": "step", "id": "a", "t": t if rng.integers(4) else float(rng.normal()), "h": h})
            t += h if math.isfinite(h) and h > 0 else 0.0
        elif kind == 8:
            ops.append({"op": "get", "id": "a", "names": OUTPUT_NAMES + ["k1", "rk4_max_step"]})
        elif kind == 9:
            ops.append({"op": "get_state", "id": "a", "slot": "s"})
            saved = True
        elif kind == 10 and saved:
            ops += [{"op": "serialize", "id": "a", "slot": "s", "blob": "b"},
                    {"op": "deserialize", "id": "a", "blob": "b", "slot": "s"}, {"op": "set_state", "id": "a", "slot": "s"}]
        else:
            ops.append({"op": "reset", "id": "a"})
            t = 0.0
    return ops + [{"op": "terminate", "id": "a"}]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_call_sequences_never_crash_the_host(native_shearer_fmu, seed):
    """Whatever the order and the arguments: a status (never fmi2Fatal), values that are
    numbers, and a host process that ends normally (run_script raises if it does not)."""
    results = run_script(native_shearer_fmu, _random_calls(seed))
    assert all(r["status"] in (0, 1, 2, 3) for r in results[:-1])
    assert sum(r["status"] == 0 for r in results) > len(results) // 3     # not all refused
    assert any(r["status"] == 0 and r.get("values") for r in results)
    for r in results:
        assert all(isinstance(v, float) for v in r.get("values", {}).values())
