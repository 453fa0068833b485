"""One behaviour after a refused step, for every FMU of the project (docs/fmu.md, "After a
refused step: Discard, Error, Terminate"): the same script on CoalShearer (pythonfmu, native
FMI 2.0, native FMI 3.0), CuttingLoad and HydraulicCylinder, and the same answers.

The script: a good step, a refused one (a NaN input; CuttingLoad, which has none: a step at
another time than its own), the status queries (FMI 3.0: the refused doStep's own
terminateSimulation and lastSuccessfulTime), the outputs (kept, bit for bit), which calls
are refused then, the step again from the kept (FMI 2.0: restored) state (the bits of a
run that never failed), fmi2Terminate and the queries after it, a failed initialization and
what is refused after it; then fmpy.simulate_fmu of a run that is refused half-way (raises,
never a shortened result) and the project's runner (engines.fmpy_fmu through run_isolated:
refusal.FmuRefused naming the time and the variable, with the rows before it)."""
from __future__ import annotations

import contextlib
import ctypes
import io
import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from fmu_tools import run_script
from shearer_host.engines import run_isolated
from shearer_host.refusal import FmuRefused

OK, DISCARD, ERROR = 0, 2, 3
H = 1e-3
T_FAIL = 0.5      # the runner's input turns NaN here
T_END = 1.0


@dataclass(frozen=True)
class Case:
    """One FMU under the script. refuse: inputs that make a step refused (None: a step at
    another time); named: what the refusal's log line names; later: a Real set after the
    refusal (FMI 2.0: refused in stepFailed); bad_parameter: (type, name, value) failing
    initialization, and the word its log line names; run_input: the input the runner
    turns NaN at T_FAIL (None: the runner is given bad_parameter instead)."""
    fixture: str
    fmi3: bool
    record: tuple
    refuse: dict | None
    named: str
    later: dict
    bad_parameter: tuple
    run_input: str | None
    start: dict = field(default_factory=dict)


CASES = {
    "CoalShearer-pythonfmu": Case("coal_shearer_fmu", False, ("u", "theta", "phi1_dot"), {"f1": math.nan},
                                  "input f1 = nan", {"f1": 0.0}, ("Real", "k1", -1.0, "k1"), "f1"),
    "CoalShearer-native-fmi2": Case("native_shearer_fmu", False, ("u", "theta", "phi1_dot"), {"f1": math.nan},
                                    "input f1 = nan", {"f1": 0.0}, ("Real", "k1", -1.0, "k1"), "f1"),
    "CoalShearer-native-fmi3": Case("native_fmi3_fmu", True, ("u", "theta", "phi1_dot"), {"f1": math.nan},
                                    "input f1 = nan", {"f1": 0.0}, ("Real", "k1", -1.0, "k1"), "f1"),
    "CuttingLoad": Case("cutting_load_fmu", False, ("f1", "f2"), None, "doStep at t = 0.5 s",
                        {"F0_1": 1.0}, ("String", "trace_file", "/nonexistent/trace.csv", "trace_file"), None),
    "HydraulicCylinder": Case("cylinder_fmu", False, ("F_cyl", "K_cyl"), {"s": math.nan}, "input s = nan",
                              {"s": 0.0}, ("Real", "k", -1.0, "k"), "s"),
}

# The answers every FMU gives (FMI 3.0 has no stepFailed: its Discard leaves it as it was).
EXPECTED_FMI2 = {
    "good step": OK, "refused step": DISCARD, "log names it": True,
    "terminated": (OK, False), "last successful time": (OK, H), "fmi2GetStatus(fmi2DoStepStatus)": DISCARD,
    "outputs kept bit for bit": True,
    "set after the refusal": ERROR, "step again as it was": ERROR,
    "step from the restored state": OK, "the bits of a run that never failed": True,
    "terminate": OK, "terminated after fmi2Terminate": (OK, False), "last successful time after it": (OK, 2 * H),
    "failed initialization": ERROR, "its log names it": True, "a query after it": ERROR, "a step after it": ERROR,
    "fmpy.simulate_fmu": "FMICallException",
}
EXPECTED_FMI3 = {**EXPECTED_FMI2, "fmi2GetStatus(fmi2DoStepStatus)": None,
                 "set after the refusal": OK, "step again as it was": DISCARD, "a query after it": None}


def _logs_name(result, words) -> bool:
    return any(words in line["message"] for line in result["log"])


def _same_bits(a, b) -> bool:
    return np.asarray(a, dtype=float).tobytes() == np.asarray(b, dtype=float).tobytes()


def _fmi2_answers(case, fmu) -> dict:
    """The script through tests/fmu_harness.py (a fresh process: pythonfmu keeps its modules)."""
    record = list(case.record)
    t_refused = H if case.refuse else T_FAIL
    kind, name, value, _ = case.bad_parameter
    ops = [
        {"op": "instantiate", "id": "a"}, {"op": "init", "id": "a"},
        {"op": "step", "id": "a", "t": 0.0, "h": H},                                  # 2
        {"op": "get", "id": "a", "names": record},
        {"op": "get_state", "id": "a", "slot": "before"},
        {"op": "set_real", "id": "a", "values": case.refuse or {}},
        {"op": "step", "id": "a", "t": t_refused, "h": H},                            # 6
        {"op": "status", "id": "a", "query": "Boolean", "kind": 3},
        {"op": "status", "id": "a", "query": "Real", "kind": 2},
        {"op": "status", "id": "a", "query": "", "kind": 0},
        {"op": "get", "id": "a", "names": record},                                    # 10
        {"op": "set_real", "id": "a", "values": case.later},
        {"op": "step", "id": "a", "t": H, "h": H},
        {"op": "set_state", "id": "a", "slot": "before"},
        {"op": "step", "id": "a", "t": H, "h": H},                                    # 14
        {"op": "get", "id": "a", "names": record},
        {"op": "terminate_only", "id": "a"},
        {"op": "status", "id": "a", "query": "Boolean", "kind": 3},
        {"op": "status", "id": "a", "query": "Real", "kind": 2},
        {"op": "instantiate", "id": "b"},                                             # 19
        {"op": f"set_{kind.lower()}", "id": "b", "values": {name: value}},
        {"op": "init", "id": "b"},
        {"op": "status", "id": "b", "query": "Boolean", "kind": 3},
        {"op": "step", "id": "b", "t": 0.0, "h": H},
        {"op": "instantiate", "id": "c"}, {"op": "init", "id": "c"},                  # 24: never failed
        {"op": "step", "id": "c", "t": 0.0, "h": H}, {"op": "step", "id": "c", "t": H, "h": H},
        {"op": "get", "id": "c", "names": record},
        {"op": "simulate", "id": "-", "stop_time": T_END, "dt": H, **_fmpy_run(case)},  # 29
    ]
    r = run_script(fmu, ops)
    return {
        "good step": r[2]["status"], "refused step": r[6]["status"], "log names it": _logs_name(r[6], case.named),
        "terminated": (r[7]["status"], r[7].get("value")), "last successful time": (r[8]["status"], r[8].get("value")),
        "fmi2GetStatus(fmi2DoStepStatus)": r[9]["status"],
        "outputs kept bit for bit": _same_bits(list(r[10]["values"].values()), list(r[3]["values"].values())),
        "set after the refusal": r[11]["status"], "step again as it was": r[12]["status"],
        "step from the restored state": r[14]["status"],
        "the bits of a run that never failed": _same_bits(list(r[15]["values"].values()),
                                                          list(r[28]["values"].values())),
        "terminate": r[16]["status"], "terminated after fmi2Terminate": (r[17]["status"], r[17].get("value")),
        "last successful time after it": (r[18]["status"], r[18].get("value")),
        "failed initialization": r[21]["status"], "its log names it": _logs_name(r[21], case.bad_parameter[3]),
        "a query after it": r[22]["status"], "a step after it": r[23]["status"],
        "fmpy.simulate_fmu": r[29].get("raised", f"{r[29].get('rows')} rows"),
    }


def _fmpy_run(case) -> dict:
    """What fmpy.simulate_fmu and the runner are given: the input NaN from T_FAIL on, or
    the bad parameter."""
    n = round(T_END / H) + 1
    if case.run_input:
        values = [0.0] * n
        values[round(T_FAIL / H):] = [math.nan] * (n - round(T_FAIL / H))
        return {"start_values": {}, "inputs": {case.run_input: values}}
    _, name, value, _ = case.bad_parameter
    return {"start_values": {name: value}}


class _Fmi3Log:
    def __init__(self):
        self.lines = []

    def __call__(self, environment, status, category, message):
        self.lines.append((status, message.decode()))

    def names(self, words) -> bool:
        return any(words in text for _, text in self.lines)


def _fmi3_slave(fmu, tmp_path, name, log):
    from fmpy import extract, read_model_description
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(fmu))
    slave = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(fmu), str(tmp_path / name)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    slave.instantiate(loggingOn=True, logMessage=log)   # FMI 3.0: no logMessage while logging is off
    return slave, {v.name: v.valueReference for v in md.modelVariables}


def _raw_step(slave, t, h):
    """fmi3DoStep itself (fmpy raises on fmi3Discard before handing out its out arguments):
    (status, terminateSimulation, lastSuccessfulTime)."""
    event, terminate, early, last = ctypes.c_bool(), ctypes.c_bool(True), ctypes.c_bool(), ctypes.c_double(-1.0)
    status = slave.dll.fmi3DoStep(ctypes.c_void_p(slave.component), ctypes.c_double(t), ctypes.c_double(h),
                                  ctypes.c_bool(True), ctypes.byref(event), ctypes.byref(terminate),
                                  ctypes.byref(early), ctypes.byref(last))
    return status, terminate.value, last.value


def _status_of(call) -> int:
    from fmpy.fmi1 import FMICallException
    try:
        call()
        return OK
    except FMICallException as error:
        return error.status


def _fmi3_answers(case, fmu, tmp_path) -> dict:
    """The same script on FMI 3.0's functions, in this process (no Python inside the FMU)."""
    import fmpy

    record = list(case.record)
    log = _Fmi3Log()
    a, vr = _fmi3_slave(fmu, tmp_path, "a", log)
    read = lambda slave: slave.getFloat64([vr[n] for n in record])
    a.enterInitializationMode(startTime=0.0)
    a.exitInitializationMode()
    good = _status_of(lambda: a.doStep(0.0, H))
    y1 = read(a)
    a.setFloat64([vr[n] for n in case.refuse], list(case.refuse.values()))
    refused, terminate, last = _raw_step(a, H, H)
    kept = read(a)
    set_after = _status_of(lambda: a.setFloat64([vr[n] for n in case.later], list(case.later.values())))
    a.setFloat64([vr[n] for n in case.refuse], list(case.refuse.values()))
    again, _, _ = _raw_step(a, H, H)
    a.setFloat64([vr[n] for n in case.later], list(case.later.values()))
    retried, terminate_then, last_then = _raw_step(a, H, H)
    y2 = read(a)
    terminated = _status_of(a.terminate)
    kind, name, value, named = case.bad_parameter
    b_log = _Fmi3Log()
    b, _ = _fmi3_slave(fmu, tmp_path, "b", b_log)
    b.setFloat64([vr[name]], [value])
    b.enterInitializationMode(startTime=0.0)
    failed = _status_of(b.exitInitializationMode)
    step_after = _raw_step(b, 0.0, H)[0]
    c, _ = _fmi3_slave(fmu, tmp_path, "c", _Fmi3Log())
    c.enterInitializationMode(startTime=0.0)
    c.exitInitializationMode()
    c.doStep(0.0, H)
    c.doStep(H, H)
    clean = read(c)
    for slave in (a, b, c):
        slave.freeInstance()
    run = _fmpy_run(case)
    signals = np.zeros(round(T_END / H) + 1, dtype=[("time", float), (case.run_input, float)])
    signals["time"], signals[case.run_input] = np.arange(signals.size) * H, run["inputs"][case.run_input]
    with contextlib.redirect_stdout(io.StringIO()):
        try:
            result = fmpy.simulate_fmu(str(fmu), stop_time=T_END, output_interval=H, input=signals)
            simulated = f"{len(result)} rows"
        except Exception as error:
            simulated = type(error).__name__
    return {
        "good step": good, "refused step": refused, "log names it": log.names(case.named),
        "terminated": (OK, terminate), "last successful time": (OK, last),
        "fmi2GetStatus(fmi2DoStepStatus)": None,
        "outputs kept bit for bit": _same_bits(kept, y1),
        "set after the refusal": set_after, "step again as it was": again,
        "step from the restored state": retried,
        "the bits of a run that never failed": _same_bits(y2, clean),
        "terminate": terminated, "terminated after fmi2Terminate": (OK, terminate_then),
        "last successful time after it": (OK, last_then),
        "failed initialization": failed, "its log names it": b_log.names(named),
        "a query after it": None, "a step after it": step_after,
        "fmpy.simulate_fmu": simulated,
    }


@pytest.mark.parametrize("which", list(CASES))
def test_every_fmu_answers_a_refused_step_alike(which, request, tmp_path):
    case = CASES[which]
    fmu = request.getfixturevalue(case.fixture)
    answers = _fmi3_answers(case, fmu, tmp_path) if case.fmi3 else _fmi2_answers(case, fmu)
    assert answers == (EXPECTED_FMI3 if case.fmi3 else EXPECTED_FMI2)

    # the project's runner: an error naming the time and the variable, the rows before it kept
    record = list(case.record)
    with pytest.raises(FmuRefused) as refused:
        run_isolated("fmpy_fmu", fmu, T_END, H, record, **_fmpy_run(case))
    error = refused.value
    if case.run_input:
        n = round(T_FAIL / H) + 1   # rows t_0 .. T_FAIL; the step from T_FAIL was refused
        assert (error.time, error.status) == (T_FAIL, DISCARD)
        assert f"t = {T_FAIL!r} s" in str(error) and case.run_input in error.reason
        assert len(error.partial["time"]) == n and error.partial["time"][-1] == T_FAIL
        assert all(len(error.partial[name]) == n and np.isfinite(error.partial[name]).all() for name in record)
    else:   # a failed initialization: no row, the parameter named
        assert error.time is None and error.status == ERROR and case.bad_parameter[3] in error.reason


@pytest.mark.parametrize("which", [name for name, case in CASES.items() if not case.fmi3])
def test_a_status_query_given_no_value_leaves_every_fmi2_fmu_in_the_error_state(which, request):
    """fmi2Error from a status query (a NULL value) moves every FMI 2.0 FMU of the project
    alike (lifecycle.error_moves): the pythonfmu FMUs' shim as the native front, so a step
    after it is refused and fmi2Reset brings the instance back."""
    case = CASES[which]
    ops = [{"op": "instantiate", "id": "a"}, {"op": "init", "id": "a"},
           {"op": "step", "id": "a", "t": 0.0, "h": H},
           {"op": "status_null", "id": "a", "query": "Real", "kind": 2},
           {"op": "step", "id": "a", "t": H, "h": H},
           {"op": "reset", "id": "a"}, {"op": "init", "id": "a"},
           {"op": "step", "id": "a", "t": 0.0, "h": H}]
    r = run_script(request.getfixturevalue(case.fixture), ops)
    assert [r[k]["status"] for k in (2, 3, 4, 5, 7)] == [OK, ERROR, ERROR, OK, OK]
    assert any("NULL" in line["message"] or "null" in line["message"] for line in r[3]["log"])


def test_a_run_fmpy_ends_early_on_terminated_is_refused_with_its_rows(native_shearer_fmu, monkeypatch):
    """Another project's FMU may say fmi2Terminated after fmi2Discard (pythonfmu 0.7 alone
    does); fmpy.simulate_fmu then returns the rows up to there as a normal result, which the
    runner refuses, naming the time and the FMU's line, with those rows."""
    import fmpy

    from shearer_host.refusal import fmpy_simulate

    def ends_early(filename, logger=None, step_finished=None, stop_time=None, **options):
        logger(None, b"shearer", DISCARD, b"logStatusDiscard", b"input f1 = nan is not finite")
        rows = np.zeros(3, dtype=[("time", float), ("u", float)])
        rows["time"] = [0.0, 0.5, 0.5]   # fmpy records the kept state again on fmi2Terminated
        rows["u"] = [0.0, 1e-3, 1e-3]
        return rows

    monkeypatch.setattr(fmpy, "simulate_fmu", ends_early)
    with pytest.raises(FmuRefused) as refused:
        fmpy_simulate(native_shearer_fmu, stop_time=2.0, output_interval=0.5)
    error = refused.value
    assert (error.time, error.status, error.reason) == (0.5, DISCARD, "input f1 = nan is not finite")
    assert list(error.partial["time"]) == [0.0, 0.5] and list(error.partial["u"]) == [0.0, 1e-3]


@pytest.mark.parametrize("input_derivatives", [False, True], ids=["fmpy.simulate_fmu", "table run"])
@pytest.mark.parametrize("fixture", ["native_shearer_fmu", "native_fmi3_fmu"])
def test_a_diverging_run_is_refused_naming_the_time_with_the_rows_of_a_shorter_run(fixture, input_derivatives,
                                                                                  request):
    """`shearer run --fmu --dt 0.05` (run.simulate_fmu, both its paths): the paper's model
    diverges, the FMU refuses a step; the error names its start and the bound, and keeps
    the rows before it: the bits a run that ends there gives."""
    from shearer_core import HarmonicLoads, ShearerParams
    from shearer_host.run import simulate_fmu

    fmu, dt = request.getfixturevalue(fixture), 0.05
    with contextlib.redirect_stdout(io.StringIO()), pytest.raises(FmuRefused) as refused:
        simulate_fmu(ShearerParams(), HarmonicLoads(), 5.0, dt, fmu=fmu, input_derivatives=input_derivatives)
    error = refused.value
    assert error.status == DISCARD and f"step from t = {error.time!r} s" in error.reason and "refused" in error.reason
    assert f"t = {error.time!r} s" in str(error)
    n = round(error.time / dt) + 1
    assert len(error.partial["time"]) == n and error.partial["time"][-1] == error.time
    with contextlib.redirect_stdout(io.StringIO()):
        shorter = simulate_fmu(ShearerParams(), HarmonicLoads(), (n - 1) * dt, dt, fmu=fmu,
                               input_derivatives=input_derivatives)
    assert set(shorter) == set(error.partial)
    assert all(_same_bits(error.partial[name], shorter[name]) for name in shorter)


def test_the_jacobi_master_reports_a_refused_step_with_its_rows():
    """engines.fmpy_master's loop (_jacobi) on two stand-in instances, one of which refuses the
    step from t = 0.5 s: FmuRefused names it, the time and its line, and keeps rows t_0 .. 0.5."""
    from types import SimpleNamespace

    from fmpy.fmi1 import FMICallException
    from shearer_host import engines
    from shearer_host.refusal import FmuLog

    class Slave:
        def __init__(self, instance):
            self.instance, self.time = instance, 0.0

        def __getattr__(self, method):   # the other life-cycle calls: accepted
            return lambda *args, **kwargs: None

        def doStep(self, currentCommunicationPoint, communicationStepSize):
            if self.instance.name == "cylinder" and currentCommunicationPoint >= T_FAIL:
                self.instance.log.fmi2(None, b"cylinder", DISCARD, b"logStatusDiscard", b"input s = nan is not finite")
                raise FMICallException("fmi2DoStep", DISCARD)
            self.time = currentCommunicationPoint + communicationStepSize

        def getReal(self, vrs):
            return [self.time] * len(vrs)

    def instance(name):
        made = SimpleNamespace(name=name, variables={"y": SimpleNamespace(valueReference=0, type="Real")},
                               log=FmuLog(echo=False), set=lambda name, value: None)
        made.fmu = Slave(made)
        made.instantiate = lambda: None
        made.get_real = lambda variable: made.fmu.getReal([0])[0]
        return made

    inst = {"shearer": instance("shearer"), "cylinder": instance("cylinder")}
    n, dt = 8, 0.125
    with pytest.raises(FmuRefused) as refused:
        engines._jacobi(inst, [], {}, n, dt, ["shearer.y"], zero_first_step=False)
    error = refused.value
    assert (error.fmu, error.time, error.status, error.reason) == ("cylinder", T_FAIL, DISCARD,
                                                                  "input s = nan is not finite")
    assert error.partial["time"] == [0.0, 0.125, 0.25, 0.375, 0.5] and error.partial["shearer.y"][-1] == 0.5


def test_a_pythonfmu_state_made_from_bytes_knows_its_time_after_its_next_step(coal_shearer_fmu):
    """The one difference docs/fmu.md names: the shim's time is not in the slave's bytes."""
    r = run_script(coal_shearer_fmu, [
        {"op": "instantiate", "id": "a"}, {"op": "init", "id": "a"},
        {"op": "step", "id": "a", "t": 0.0, "h": H},
        {"op": "get_state", "id": "a", "slot": "s"}, {"op": "serialize", "id": "a", "slot": "s", "blob": "b"},
        {"op": "deserialize", "id": "a", "blob": "b", "slot": "from bytes"},
        {"op": "set_state", "id": "a", "slot": "from bytes"},
        {"op": "status", "id": "a", "query": "Real", "kind": 2},                     # 7
        {"op": "step", "id": "a", "t": H, "h": H},
        {"op": "status", "id": "a", "query": "Real", "kind": 2},
        {"op": "set_state", "id": "a", "slot": "s"},                                 # a state taken here: known
        {"op": "status", "id": "a", "query": "Real", "kind": 2},
    ])
    assert r[7]["status"] == DISCARD and _logs_name(r[7], "not known for an FMU state made from bytes")
    assert (r[8]["status"], r[9]["status"], r[9]["value"]) == (OK, OK, 2 * H)
    assert (r[11]["status"], r[11]["value"]) == (OK, H)
