"""The native FMI 3.0 CoalShearer (build/native/fmi3/CoalShearer.fmu, shearer_host.native --fmi 3):
the FMI 2.0 FMU's instance code behind a thin FMI 3.0 front (fmu_src/native/fmi3_shearer.c).

- `fmpy validate` is clean, and its variables are the FMI 2.0 FMU's (value references,
  causality, variability, units, start values, minima), plus FMI 3.0's independent `time`;
- co-simulation gives the FMI 2.0 FMU's bits: the 30 s paper case through fmpy, each FMU in
  its own process;
- a C host without Python (tests/fmu/case_host.c, its fmi3 mode) runs it, and gets the FMI 2.0
  FMU's bits from case_host's fmu mode;
- FMU states: get/set and serialize/deserialize continue bit for bit; bytes of the FMI 2.0 FMU,
  damaged or truncated ones are refused with fmi3Error and a log line;
- the life cycle: FMI 3.0's allowed calls in each state a co-simulation instance enters, the
  expectations pasted from the standard (not from shearer_core.lifecycle_fmi3), and fmi3Error
  leaving the instance terminated.
"""
from __future__ import annotations

import ctypes
import shutil
import subprocess
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest

from compare import same_bits
from cosim_tools import fmpy_input_run
from system_tools import require_tool
from test_wine import N_STEPS, PRESET_NAMES, fmu_case, run_host
from shearer_core.interface import OUTPUTS, VARIABLES
from shearer_host import native, toolchain

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException   # noqa: E402  (fmpy's exception for a status above warning)
from fmpy.fmi3 import FMU3Slave   # noqa: E402

HERE = Path(__file__).resolve().parent
LINUX = toolchain.TARGETS["x86_64-linux"]
VR = {v.name: vr for vr, v in enumerate(VARIABLES)}
OUTPUT_VRS = [VR[v.name] for v in OUTPUTS]


def _extract(fmu, folder: Path) -> Path:
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    return folder


def _token(folder: Path) -> str:
    return ElementTree.parse(folder / "modelDescription.xml").getroot().get("instantiationToken")


@pytest.fixture(scope="module")
def fmi3_dir(native_fmi3_fmu, tmp_path_factory):
    return _extract(native_fmi3_fmu, tmp_path_factory.mktemp("fmi3_fmu"))


# -- the model description ----------------------------------------------------------------------

def test_fmpy_validates_it_clean(native_fmi3_fmu):
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(native_fmi3_fmu)) == []
    description = fmpy.read_model_description(str(native_fmi3_fmu))
    assert description.fmiVersion == "3.0" and description.coSimulation is not None


def test_its_variables_are_the_fmi2_fmus(native_fmi3_fmu, native_shearer_fmu):
    """Same value references and attributes, read back by fmpy from both files; FMI 3.0 adds the
    independent variable only."""
    three, two = (fmpy.read_model_description(str(f)) for f in (native_fmi3_fmu, native_shearer_fmu))

    def described(variables):
        return {v.name: (v.valueReference, v.causality, v.variability, v.unit, v.displayUnit, v.start, v.min,
                         v.description, "Real" if v.type in ("Real", "Float64") else v.type) for v in variables}

    ours, theirs = described(three.modelVariables), described(two.modelVariables)
    time = ours.pop("time")
    assert ours == theirs
    assert time[:3] == (native.TIME_VR, "independent", "continuous") and time[5] is None
    assert [v.name for v in native.variables()] == sorted(theirs, key=lambda n: theirs[n][0])
    assert {u.variable.name for u in three.outputs} == {u.variable.name for u in two.outputs}
    assert {u.variable.name for u in three.initialUnknowns} == {u.variable.name for u in two.initialUnknowns}
    assert {u.name for u in three.unitDefinitions} >= {u.name for u in two.unitDefinitions}
    assert three.defaultExperiment.stopTime == two.defaultExperiment.stopTime


@pytest.mark.parametrize("target", [t.name for t in native.FMI3.targets])
def test_the_fmi3_front_compiles_without_a_warning(fmi3_dir, tmp_path, target):
    """fmi3_shearer.c with the strict warnings it is built with, as errors, for every target."""
    sources = fmi3_dir / "sources"
    done = subprocess.run([*toolchain.compiler(target), *native.CFLAGS, *native.WARNINGS[native.FMI3.front.name],
                           "-Werror", f"-I{sources}", "-c", str(sources / native.FMI3.front.name),
                           "-o", str(tmp_path / "front.o")], capture_output=True, text=True)
    assert done.returncode == 0 and not done.stderr, done.stderr


def test_both_fronts_and_the_instance_layer_compile_without_a_warning_with_gcc(fmi3_dir, native_shearer_fmu,
                                                                              tmp_path):
    """The hand-written C of both FMUs, as above, with the host's gcc: it warns where clang does
    not (-Wtype-limits, in -Wextra)."""
    gcc = require_tool("gcc", "the native FMUs' C is held free of gcc's warnings too")
    fmi2_dir = _extract(native_shearer_fmu, tmp_path / "fmi2")
    for fmi, sources in ((2, fmi2_dir / "sources"), (3, fmi3_dir / "sources")):
        for name in native.hand_written(fmi):
            done = subprocess.run([gcc, *native.CFLAGS, *native.WARNINGS[name], "-Werror",
                                   f"-I{sources}", "-c", str(sources / name), "-o", str(tmp_path / "unit.o")],
                                  capture_output=True, text=True)
            assert done.returncode == 0 and not done.stderr, f"FMI {fmi} {name}: {done.stderr}"


# -- the same bits as FMI 2.0 -------------------------------------------------------------------

def test_the_paper_case_gives_the_fmi2_bits_through_fmpy(native_fmi3_fmu, native_shearer_fmu):
    """30 s of the paper's case at 1 ms (chaotic: one ulp anywhere would show by 30 s)."""
    runs = [fmpy_input_run(fmu, "HarmonicLoads()", 30.0, 1e-3) for fmu in (native_fmi3_fmu, native_shearer_fmu)]
    ours, theirs = ({k: np.asarray(v) for k, v in run.items()} for run in runs)
    assert set(ours) == set(theirs) and len(ours["time"]) == 30001
    assert np.max(np.abs(theirs["phi1"])) > 1e-4 and np.all(np.isfinite(theirs["phi1"]))
    for name in theirs:
        assert ours[name].tobytes() == theirs[name].tobytes(), name


@pytest.fixture(scope="module")
def c_host(native_fmi3_fmu, tmp_path_factory) -> Path:
    """case_host for this machine (zig cc), with the FMI 2.0 and 3.0 headers and _dostep.h."""
    folder = _extract(native_fmi3_fmu, tmp_path_factory.mktemp("fmi3_case_host"))
    host = folder / "case_host"
    subprocess.run([*toolchain.compiler(LINUX), "-O1", "-std=c99", "-Wall", "-Wextra", "-Werror",
                    f"-I{folder / 'sources'}", f"-I{native.fmi_headers_dir()}", str(HERE / "case_host.c"),
                    "-o", str(host), "-ldl"], check=True, cwd=folder)
    return host


@pytest.mark.parametrize("preset", PRESET_NAMES)
def test_a_c_host_without_python_gets_the_fmi2_bits(c_host, native_fmi3_fmu, native_shearer_fmu, preset, tmp_path):
    """The 30 s case through FMI 3.0 co-simulation in a C host (no Python in the process: the
    .so is dlopened by a C program), against the FMI 2.0 FMU in the same host."""
    three = _extract(native_fmi3_fmu, tmp_path / "three")
    two = _extract(native_shearer_fmu, tmp_path / "two")
    guid = ElementTree.parse(two / "modelDescription.xml").getroot().get("guid")
    ours = run_host(c_host, ["fmi3", three / LINUX.binary(native.MODEL, 3), _token(three)], fmu_case(preset),
                    tmp_path / "run3")
    theirs = run_host(c_host, ["fmu", two / LINUX.binary(native.MODEL, 2), guid], fmu_case(preset), tmp_path / "run2")
    assert ours.shape == (N_STEPS + 1, len(OUTPUTS)) and np.max(np.abs(theirs[:, 3])) > 1e-4
    assert ours.tobytes() == theirs.tobytes()


def test_the_c_host_fails_on_a_wrong_token(c_host, native_fmi3_fmu, tmp_path):
    three = _extract(native_fmi3_fmu, tmp_path / "three")
    with pytest.raises(AssertionError, match="exit 3"):
        run_host(c_host, ["fmi3", three / LINUX.binary(native.MODEL, 3), "{not-the-token}"], fmu_case("paper"),
                 tmp_path / "run")


# -- through fmpy's FMI 3.0 calls -----------------------------------------------------------------

class Logged:
    """An FMI 3.0 logMessage callback that keeps (status, message)."""

    def __init__(self):
        self.lines = []

    def __call__(self, environment, status, category, message):
        self.lines.append((status, message.decode()))

    def errors(self) -> str:
        return "\n".join(text for status, text in self.lines if status >= 3)


def _instance(fmi3_dir: Path, name="t") -> tuple:
    log = Logged()
    fmu = FMU3Slave(guid=_token(fmi3_dir), unzipDirectory=str(fmi3_dir), modelIdentifier=native.MODEL,
                    instanceName=name)
    fmu.instantiate(loggingOn=True, logMessage=log)
    return fmu, log


def _started(fmi3_dir: Path, name="t"):
    fmu, log = _instance(fmi3_dir, name)
    fmu.setFloat64([VR["f1"], VR["f2"]], [2e4, -3e4])
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    return fmu, log


def _steps(fmu, t0, n, H=1e-3) -> np.ndarray:
    rows = []
    for k in range(n):
        fmu.setFloat64([VR["f1"]], [2e4 * np.sin(7.0 * (t0 + k * H))])
        fmu.doStep(t0 + k * H, H)
        rows.append(fmu.getFloat64(OUTPUT_VRS))
    return np.array(rows)


def test_fmu_states_continue_bit_for_bit(fmi3_dir):
    fmu, _ = _started(fmi3_dir)
    _steps(fmu, 0.0, 300)
    state = fmu.getFMUState()
    blob = fmu.serializeFMUState(state)
    first = _steps(fmu, 0.3, 300)
    fmu.setFMUState(state)
    again = _steps(fmu, 0.3, 300)
    other, _ = _instance(fmi3_dir, "other")
    other.setFMUState(other.deserializeFMUState(blob))
    restored = _steps(other, 0.3, 300)
    assert np.max(np.abs(first[:, 3])) > 1e-6
    assert again.tobytes() == first.tobytes() and restored.tobytes() == first.tobytes()
    end = (0.3 + 299 * 1e-3) + 1e-3   # the last step's t + H, as the instance adds them
    assert fmu.getFloat64([native.TIME_VR]) == [end] and other.getFloat64([native.TIME_VR]) == [end]
    fmu.freeFMUState(state)
    for f in (fmu, other):
        f.terminate()
        f.freeInstance()


def _fmi2_state_bytes(native_shearer_fmu, tmp_path) -> bytes:
    from fmpy.fmi2 import FMU2Slave
    folder = _extract(native_shearer_fmu, tmp_path / "two")
    guid = ElementTree.parse(folder / "modelDescription.xml").getroot().get("guid")
    two = FMU2Slave(guid=guid, unzipDirectory=str(folder), modelIdentifier=native.MODEL, instanceName="two")
    two.instantiate()
    two.setupExperiment(startTime=0.0)
    two.enterInitializationMode()
    two.exitInitializationMode()
    blob = two.serializeFMUstate(two.getFMUstate())
    two.terminate()
    two.freeInstance()
    return bytes(blob)


def test_foreign_and_damaged_state_bytes_are_refused(fmi3_dir, native_shearer_fmu, tmp_path):
    fmu, _ = _started(fmi3_dir)
    good = bytes(fmu.serializeFMUState(fmu.getFMUState()))
    damaged = bytearray(good)
    damaged[-20] ^= 0x10
    cases = {"the FMI 2.0 FMU's": (_fmi2_state_bytes(native_shearer_fmu, tmp_path), "another build"),
             "damaged": (bytes(damaged), "checksum"), "truncated": (good[:-1], "not a serialized state"),
             "empty": (b"", "refused")}
    for case, (blob, words) in cases.items():
        fmu, log = _started(fmi3_dir, case)
        with pytest.raises(FMICallException) as refused:
            fmu.deserializeFMUState(blob)
        assert refused.value.status == 3, case
        assert "fmi3DeserializeFMUState" in log.errors() and words in log.errors(), (case, log.errors())


# -- the life cycle ---------------------------------------------------------------------------------

# FMI 3.0.1 (2.3 "State Machine and Semantics", 4.2 "Step Mode"), for a co-simulation instance
# without event mode: the states of those a CS instance enters in which the standard allows each call.
ALL = {"instantiated", "initializationMode", "stepMode", "terminated"}
STANDARD_CS = {
    "fmi3EnterInitializationMode": {"instantiated"},
    "fmi3ExitInitializationMode": {"initializationMode"},
    "fmi3DoStep": {"stepMode"},
    "fmi3Terminate": {"stepMode"},            # super state Initialized
    "fmi3GetFloat64": ALL,                    # start values in instantiated, final ones in terminated
    "fmi3SetFloat64": {"instantiated", "initializationMode", "stepMode"},
    "fmi3GetBoolean": ALL,
    "fmi3GetFMUState": ALL,                   # super state FMU State Settable
    "fmi3SetDebugLogging": ALL,
    "fmi3Reset": ALL,
    "fmi3EnterEventMode": set(),              # stepMode only with eventModeUsed (hasEventMode = false)
    "fmi3EnterStepMode": set(),               # from eventMode only
    "fmi3GetContinuousStateDerivatives": set(),   # Model Exchange only
    "fmi3SetTime": set(),                     # Model Exchange only
}


# FMI 3.0.1 (2.3, 3.2 "Continuous-Time Mode"), for a Model Exchange instance: the states of those
# an ME instance enters in which the standard allows each call.
ME_ALL = {"instantiated", "initializationMode", "eventMode", "continuousTimeMode", "terminated"}
SOLVED = {"initializationMode", "eventMode", "continuousTimeMode", "terminated"}
STANDARD_ME = {
    "fmi3EnterInitializationMode": {"instantiated"},
    "fmi3ExitInitializationMode": {"initializationMode"},
    "fmi3EnterContinuousTimeMode": {"eventMode"},
    "fmi3EnterEventMode": {"continuousTimeMode"},
    "fmi3UpdateDiscreteStates": {"eventMode"},
    "fmi3Terminate": {"eventMode", "continuousTimeMode"},
    "fmi3SetTime": {"eventMode", "continuousTimeMode"},
    "fmi3SetContinuousStates": {"continuousTimeMode"},
    "fmi3CompletedIntegratorStep": {"continuousTimeMode"},
    "fmi3GetContinuousStateDerivatives": SOLVED,
    "fmi3GetContinuousStates": SOLVED,
    "fmi3GetFloat64": ME_ALL,
    "fmi3SetFloat64": {"instantiated", "initializationMode", "eventMode", "continuousTimeMode"},   # an input
    "fmi3GetNumberOfContinuousStates": ME_ALL,
    "fmi3GetFMUState": ME_ALL,
    "fmi3Reset": ME_ALL,
    "fmi3DoStep": set(),                      # Co-Simulation only
    "fmi3EnterStepMode": set(),               # Co-Simulation only
}


def _me_in_state(fmi3_dir, state):
    from fmpy.fmi3 import FMU3Model
    log = Logged()
    fmu = FMU3Model(guid=_token(fmi3_dir), unzipDirectory=str(fmi3_dir), modelIdentifier=native.MODEL,
                    instanceName=state)
    fmu.instantiate(loggingOn=True, logMessage=log)
    if state != "instantiated":
        fmu.enterInitializationMode(startTime=0.0)
    if state in ("eventMode", "continuousTimeMode", "terminated"):
        fmu.exitInitializationMode()
    if state == "continuousTimeMode":
        fmu.enterContinuousTimeMode()
    if state == "terminated":
        fmu.terminate()
    return fmu, log


def _in_state(fmi3_dir, state):
    fmu, log = _instance(fmi3_dir, state)
    if state in ("initializationMode", "stepMode", "terminated"):
        fmu.enterInitializationMode(startTime=0.0)
    if state in ("stepMode", "terminated"):
        fmu.exitInitializationMode()
        fmu.doStep(0.0, 1e-3)
    if state == "terminated":
        fmu.terminate()
    return fmu, log


def _call(fmu, function):
    """Call `function` with valid arguments; its status."""
    c, lib = fmu.component, fmu.dll
    vr = (ctypes.c_uint32 * 1)(VR["f1"])
    value = (ctypes.c_double * 1)(0.0)
    flags = [ctypes.c_bool() for _ in range(3)]
    reached = ctypes.c_double()
    state = ctypes.c_void_p()
    arguments = {
        "fmi3EnterInitializationMode": (ctypes.c_bool(False), ctypes.c_double(0.0), ctypes.c_double(0.0),
                                        ctypes.c_bool(False), ctypes.c_double(0.0)),
        "fmi3ExitInitializationMode": (), "fmi3Terminate": (), "fmi3Reset": (), "fmi3EnterEventMode": (),
        "fmi3EnterStepMode": (),
        "fmi3DoStep": (ctypes.c_double(1e-3), ctypes.c_double(1e-3), ctypes.c_bool(True), *map(ctypes.byref, flags),
                       ctypes.byref(reached)),
        "fmi3GetFloat64": (vr, ctypes.c_size_t(1), value, ctypes.c_size_t(1)),
        "fmi3SetFloat64": (vr, ctypes.c_size_t(1), value, ctypes.c_size_t(1)),
        "fmi3GetBoolean": ((ctypes.c_uint32 * 1)(VR["external_hydraulics"]), ctypes.c_size_t(1),
                           (ctypes.c_bool * 1)(), ctypes.c_size_t(1)),
        "fmi3GetFMUState": (ctypes.byref(state),),
        "fmi3SetDebugLogging": (ctypes.c_bool(True), ctypes.c_size_t(0), None),
        "fmi3GetContinuousStateDerivatives": ((ctypes.c_double * 10)(), ctypes.c_size_t(10)),
        "fmi3SetTime": (ctypes.c_double(0.0),),
        "fmi3EnterContinuousTimeMode": (),
        "fmi3UpdateDiscreteStates": tuple(ctypes.byref(ctypes.c_bool()) for _ in range(5))
        + (ctypes.byref(ctypes.c_double()),),
        "fmi3SetContinuousStates": ((ctypes.c_double * 10)(), ctypes.c_size_t(10)),
        "fmi3GetContinuousStates": ((ctypes.c_double * 10)(), ctypes.c_size_t(10)),
        "fmi3CompletedIntegratorStep": (ctypes.c_bool(True), ctypes.byref(flags[0]), ctypes.byref(flags[1])),
        "fmi3GetNumberOfContinuousStates": (ctypes.byref(ctypes.c_size_t()),),
    }[function]
    f = getattr(lib, function)
    f.restype = ctypes.c_int
    return f(ctypes.c_void_p(c), *arguments)


@pytest.mark.parametrize("state", sorted(ALL))
def test_each_call_is_allowed_where_fmi3_allows_it(fmi3_dir, state):
    wrong = []
    for function, states in STANDARD_CS.items():
        fmu, log = _in_state(fmi3_dir, state)   # afresh: a refused call terminates the instance
        status = _call(fmu, function)
        if (status == 0) != (state in states):
            wrong.append(f"{function} in {state}: status {status}")
        elif status != 0 and function not in log.errors():
            wrong.append(f"{function} in {state}: refused without a log line naming it")
    assert not wrong, "\n".join(wrong)


@pytest.mark.parametrize("state", sorted(ME_ALL))
def test_each_model_exchange_call_is_allowed_where_fmi3_allows_it(fmi3_dir, state):
    wrong = []
    for function, states in STANDARD_ME.items():
        fmu, log = _me_in_state(fmi3_dir, state)
        status = _call(fmu, function)
        if (status == 0) != (state in states):
            wrong.append(f"{function} in {state}: status {status} {log.errors()[-200:]}")
        elif status != 0 and function not in log.errors():
            wrong.append(f"{function} in {state}: refused without a log line naming it")
    assert not wrong, "\n".join(wrong)


def test_an_error_leaves_the_instance_terminated_until_reset(fmi3_dir):
    """FMI 3.0: 'If any function called in super state FMUStateSettable returns fmi3Error, the
    FMU enters state Terminated' (2.3); fmi3Reset is allowed there and leads to instantiated."""
    fmu, log = _in_state(fmi3_dir, "stepMode")
    assert _call(fmu, "fmi3EnterInitializationMode") == 3   # not allowed in stepMode
    assert _call(fmu, "fmi3DoStep") == 3 and "not allowed in state terminated" in log.errors()
    assert _call(fmu, "fmi3GetFloat64") == 0
    assert _call(fmu, "fmi3Reset") == 0 and _call(fmu, "fmi3EnterInitializationMode") == 0


def test_a_step_past_the_stop_time_is_an_error(fmi3_dir):
    fmu, log = _instance(fmi3_dir)
    fmu.enterInitializationMode(startTime=0.0, stopTime=2e-3)
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 1e-3)
    fmu.doStep(1e-3, 1e-3)   # ends at the stop time (to within the host's rounding)
    with pytest.raises(FMICallException):
        fmu.doStep(2e-3, 1e-3)
    assert "after the stop time" in log.errors()


def test_event_mode_and_other_interface_types_are_refused_at_instantiation(fmi3_dir):
    log = Logged()
    fmu = FMU3Slave(guid=_token(fmi3_dir), unzipDirectory=str(fmi3_dir), modelIdentifier=native.MODEL,
                    instanceName="events")
    with pytest.raises(Exception):
        fmu.instantiate(loggingOn=True, eventModeUsed=True, logMessage=log)
    assert "eventModeUsed must be false" in log.errors()


# -- Model Exchange ---------------------------------------------------------------------------------

def test_it_declares_model_exchange_as_the_fmi2_fmu_does(native_fmi3_fmu, native_shearer_fmu):
    """The same states, derivatives, nominals and dependencies (fmpy reads both), no events."""
    three, two = (fmpy.read_model_description(str(f)) for f in (native_fmi3_fmu, native_shearer_fmu))
    assert three.modelExchange is not None and three.coSimulation is not None
    assert three.modelExchange.modelIdentifier == three.coSimulation.modelIdentifier == native.MODEL
    assert three.numberOfContinuousStates == two.numberOfContinuousStates == 10
    assert three.numberOfEventIndicators == two.numberOfEventIndicators == 0
    pairs = [(u.variable.name, u.variable.derivative.name, u.variable.derivative.nominal) for u in three.derivatives]
    assert pairs == [(u.variable.name, u.variable.derivative.name, u.variable.derivative.nominal)
                     for u in two.derivatives]

    def dependencies(unknowns):
        return {u.variable.name: sorted(d.name for d in (u.dependencies or [])) for u in unknowns}

    for ours, theirs in ((three.outputs, two.outputs), (three.derivatives, two.derivatives),
                         (three.initialUnknowns, two.initialUnknowns)):
        assert dependencies(ours) == dependencies(theirs)
    assert any(dependencies(three.derivatives).values())   # the Jacobian's sparsity, not empty lists


ME_TIMES = np.arange(10001) * 1e-3   # the guided 10 s case, states every 1 ms


def _cvode_states(md, fmu, set_input, rtol=1e-10) -> np.ndarray:
    """fmpy's CVodeSolver over an initialized ME instance in continuous-time mode, as
    test_native_me.cvode_run drives the FMI 2.0 FMU: the input table applied at every time the
    solver sets (continuous loads), the states every ME_TIMES step."""
    from fmpy.sundials import CVodeSolver
    states = [VR[n] for n in native.STATES]

    def set_time(t):
        fmu.setTime(t)
        set_input(t)

    solver = CVodeSolver(set_time=set_time, startTime=0.0, maxStep=10.0 / 50, relativeTolerance=rtol, nx=10, nz=0,
                         get_x=fmu.getContinuousStates, set_x=fmu.setContinuousStates,
                         get_dx=getattr(fmu, "getDerivatives", None) or fmu.getContinuousStateDerivatives,
                         get_z=fmu.getEventIndicators, input=None, get_nominals=fmu.getNominalsOfContinuousStates)
    get = fmu.getFloat64 if hasattr(fmu, "getFloat64") else fmu.getReal
    out, t = [get(states)], 0.0
    for t_next in ME_TIMES[1:]:
        _, _, t = solver.step(t, t_next)
        set_time(t)
        out.append(get(states))
    return np.array(out)


def _guided_start_values():
    from shearer_host.run import start_values
    from shearer_core import ShearerParams
    return {k: float(v) for k, v in start_values(ShearerParams.guided()).items() if not isinstance(v, bool)}


def _table():
    from shearer_core import HarmonicLoads
    from shearer_host.run import input_table
    return input_table(HarmonicLoads(), 10.0, 1e-4)


def fmi3_cvode_run(fmi3_dir: Path) -> np.ndarray:
    from fmpy.fmi3 import FMU3Model
    from fmpy.simulation import Input
    md = fmpy.read_model_description(str(fmi3_dir))
    fmu = FMU3Model(guid=md.instantiationToken, unzipDirectory=str(fmi3_dir), modelIdentifier=native.MODEL,
                    instanceName="me3")
    fmu.instantiate()
    values = _guided_start_values()
    fmu.setFloat64([VR[k] for k in values], list(values.values()))
    fmu.enterInitializationMode(startTime=0.0)
    table = Input(fmu, md, _table())
    table.apply(0.0)
    fmu.exitInitializationMode()
    while fmu.updateDiscreteStates()[0]:
        pass
    fmu.enterContinuousTimeMode()
    states = _cvode_states(md, fmu, table.apply)
    fmu.terminate()
    fmu.freeInstance()
    return states


def fmi2_cvode_run(fmu_file) -> np.ndarray:
    from fmpy import extract
    from fmpy.fmi2 import FMU2Model
    from fmpy.simulation import Input
    md = fmpy.read_model_description(str(fmu_file))
    fmu = FMU2Model(guid=md.guid, unzipDirectory=extract(str(fmu_file)), modelIdentifier=native.MODEL,
                    instanceName="me2")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    values = _guided_start_values()
    fmu.setReal([VR[k] for k in values], list(values.values()))
    fmu.enterInitializationMode()
    table = Input(fmu, md, _table())
    table.apply(0.0)
    fmu.exitInitializationMode()
    while fmu.newDiscreteStates()[0]:
        pass
    fmu.enterContinuousTimeMode()
    states = _cvode_states(md, fmu, table.apply)
    fmu.terminate()
    fmu.freeInstance()
    return states


def test_its_model_exchange_under_cvode_equals_the_fmi2_fmus(fmi3_dir, native_shearer_fmu):
    """The guided 10 s case, loads as a 1e-4 s table, fmpy's CVode at rtol 1e-10 over each FMU's
    Model Exchange: the same states bit for bit (one instance code computes both FMUs'
    derivatives; the issue's bound, 1e-9 of each state's range, is checked first, to say how far
    off a failure is)."""
    ours, theirs = fmi3_cvode_run(fmi3_dir), fmi2_cvode_run(native_shearer_fmu)
    assert ours.shape == theirs.shape == (len(ME_TIMES), 10) and np.isfinite(ours).all()
    spans = theirs.max(axis=0) - theirs.min(axis=0)
    assert np.all(spans > 0)
    errors = np.max(np.abs(ours - theirs), axis=0) / spans
    assert np.max(errors) <= 1e-9, dict(zip(native.STATES, errors))
    assert ours.tobytes() == theirs.tobytes()


def test_a_c_host_runs_model_exchange_without_python(c_host, native_fmi3_fmu, native_shearer_fmu, tmp_path):
    """case_host's fmi3me mode: the guided 30 s case by the classical RK4 at 1 ms over
    fmi3GetContinuousStateDerivatives, inputs held over each step, against the FMI 2.0 FMU's
    co-simulation (the same RK4 inside its doStep, with the stages summed as the host sums
    them): every output bit for bit."""
    three = _extract(native_fmi3_fmu, tmp_path / "three")
    two = _extract(native_shearer_fmu, tmp_path / "two")
    guid = ElementTree.parse(two / "modelDescription.xml").getroot().get("guid")
    ours = run_host(c_host, ["fmi3me", three / LINUX.binary(native.MODEL, 3), _token(three)], fmu_case("guided"),
                    tmp_path / "me")
    theirs = run_host(c_host, ["fmu", two / LINUX.binary(native.MODEL, 2), guid], fmu_case("guided"), tmp_path / "cs")
    peak = np.max(np.abs(theirs), axis=0)
    assert np.all(peak[:10] > 0) and np.isfinite(ours).all()
    worst = np.max(np.abs(ours - theirs) / np.where(peak > 0, peak, 1.0), axis=0)
    assert ours.tobytes() == theirs.tobytes(), sorted(zip(worst, [v.name for v in OUTPUTS]), reverse=True)[:5]


# -- directional derivatives --------------------------------------------------------------------------

def _jacobian_case():
    sys_path = str(HERE.parent / "core")
    import sys
    if sys_path not in sys.path:
        sys.path.insert(0, sys_path)
    from test_jacobian import random_case   # an admissible state and port inputs as a cylinder gives them
    return random_case


def _exact(x, inputs, params):
    from shearer_core import jacobian
    _, A, B, C, D = jacobian.jacobians(x, inputs, params, external=True)
    return np.block([[A, B], [C, D]])


DERIVATIVE_VRS = [native.variables().index(next(v for v in native.variables() if v.name == f"der({n})"))
                  for n in native.STATES]
STATE_VRS = [VR[n] for n in native.STATES]


def _by_columns(fmu, knowns) -> np.ndarray:
    """d(x', outputs)/d knowns, one fmi3GetDirectionalDerivative call per column."""
    unknowns = DERIVATIVE_VRS + OUTPUT_VRS
    return np.array([fmu.getDirectionalDerivative(unknowns, [k], [1.0]) for k in knowns]).T


def test_directional_derivatives_are_the_exact_jacobian_in_both_interfaces(fmi3_dir):
    """Model Exchange at random admissible states (guided, the external port) and co-simulation
    after 20 steps: every column equals shearer_core.jacobian bit for bit (what
    test_native_dd.py holds the FMI 2.0 FMU to, against finite differences too)."""
    from fmpy.fmi3 import FMU3Model
    from shearer_core import ShearerParams
    from shearer_core.dostep import INPUTS as KERNEL_INPUTS
    params = ShearerParams.guided()
    values = _guided_start_values()
    input_vrs = [VR[n] for n in KERNEL_INPUTS]
    knowns = STATE_VRS + input_vrs
    root = ElementTree.parse(fmi3_dir / "modelDescription.xml").getroot()   # fmpy 0.3 does not read it for FMI 3.0
    assert all(root.find(kind).get("providesDirectionalDerivatives") == "true"
               for kind in ("ModelExchange", "CoSimulation"))

    me = FMU3Model(guid=_token(fmi3_dir), unzipDirectory=str(fmi3_dir), modelIdentifier=native.MODEL,
                   instanceName="dd")
    me.instantiate()
    me.setFloat64([VR[k] for k in values], list(values.values()))
    me.setBoolean([VR["external_hydraulics"]], [True])
    me.enterInitializationMode(startTime=0.0)
    me.exitInitializationMode()
    me.enterContinuousTimeMode()
    rng = np.random.default_rng(18)
    random_case = _jacobian_case()
    for _ in range(3):
        x, inputs, _ = random_case(rng, params, True, held=False)
        me.setFloat64(input_vrs, [float(v) for v in inputs])
        me.setContinuousStates((ctypes.c_double * 10)(*map(float, x)), 10)
        J = _by_columns(me, knowns)
        assert same_bits(J, _exact(x, inputs, params))
        assert np.any(J[:10, :10])

    cs, _ = _instance(fmi3_dir, "dd-cs")
    cs.setFloat64([VR[k] for k in values], list(values.values()))
    cs.setBoolean([VR["external_hydraulics"]], [True])
    cs.enterInitializationMode(startTime=0.0)
    cs.exitInitializationMode()
    inputs = [900.0, 700.0, 800.0, 600.0, 1e4, -2e4, -1e6, -1e4, -2e6, -3e4, 3e3, -2e3]   # ..., tau_arm1, tau_arm2
    cs.setFloat64(input_vrs, inputs)
    for k in range(20):
        cs.doStep(k * 1e-3, 1e-3)
    x = cs.getFloat64(STATE_VRS)
    assert same_bits(_by_columns(cs, knowns), _exact(x, inputs, params))


def test_a_directional_derivative_by_time_or_of_wrong_sizes_is_refused(fmi3_dir):
    fmu, log = _started(fmi3_dir, "dd-refused")
    with pytest.raises(FMICallException):
        fmu.getDirectionalDerivative([OUTPUT_VRS[0]], [native.TIME_VR], [1.0])
    assert "fmi3GetDirectionalDerivative" in log.errors()
    fmu, log = _started(fmi3_dir, "dd-sizes")
    with pytest.raises(FMICallException):
        fmu.getDirectionalDerivative([OUTPUT_VRS[0]], [STATE_VRS[0]], [1.0], nSensitivity=2)
    assert "are scalars" in log.errors()
