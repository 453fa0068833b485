"""Loads between communication points in the FMI 3.0 CoalShearer: intermediate update (issue 20).

FMI 3.0 has no fmi3SetInputDerivatives; "the same input approximation that was possible in
FMI 2.0 with fmi2SetInputDerivatives" is made "by evaluation of the approximation polynomial
by the importer" in intermediateUpdateMode (FMI 3.0.1, 4.2.3). Through fmpy's FMU3Slave (a
ctypes host calling the FMU's C functions and taking its callback):

- the model description: providesIntermediateUpdate, intermediateUpdate on exactly the inputs
  the doStep reads at its stages (f1..f4, F_cyl1, F_cyl2);
- the callback comes at every RK4 stage time after the step's start, in time order, with
  intermediateVariableSetRequested and nothing else;
- an importer evaluating the FMI 2.0 derivatives' polynomial there gets the core stepper's
  FMI 2.0 answer (with those derivatives) to round-off, loads and the hydraulic port;
- an importer giving the exact loads there gets the core's continuous-load RK4
  (`shearer_core.simulate`) to round-off: the loads are no longer held;
- a callback but no required variables, or none at all: the held inputs, bit for bit;
- the refusals: a variable that cannot be intermediate at instantiation, a set of a variable
  not required, a read, the calls that would end, reset, free or restore the stepping
  instance inside the callback (also after a refused call there), and a NaN set there, each
  named in the log;
- a C host (tests/fmu/iu_host.c) doing all of that in its callback gets the refusals, and
  under valgrind touches no freed memory and leaks nothing;
- a C host without Python (case_host's fmi3iu) gets the Python host's bits.
"""
from __future__ import annotations

import ctypes
import math
import subprocess
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest

from shearer_core import HarmonicLoads, ShearerParams, dostep, simulate
from shearer_core.hydraulics import PortReference, strokes_of
from shearer_core.interface import OUTPUTS, VARIABLES
from shearer_core.stepper import HeldInputStepper
from shearer_host import native
from system_tools import require_tool

from test_native_fmi3 import LINUX, Logged, _extract, _token, c_host  # noqa: F401 (a fixture)
from test_wine import PRESET_NAMES

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi3 import FMU3Slave   # noqa: E402

VR = {v.name: vr for vr, v in enumerate(VARIABLES)}
STATE = [v.name for v in OUTPUTS][:10]
H, MAX_STEP, STEPS = 1e-3, 5e-4, 150
LOADS = ("f1", "f2", "f3", "f4")
PORT = dict(k5=1e8, k6=1e8, c5=2e5, c6=2e5)
RATED = list(dostep.RATED)
OK, DISCARD, ERROR = 0, 2, 3


@pytest.fixture(scope="module")
def fmi3_dir(native_fmi3_fmu, tmp_path_factory):
    return _extract(native_fmi3_fmu, tmp_path_factory.mktemp("fmi3_intermediate"))


def load_rates(t, order):
    loads = HarmonicLoads()
    return [F * w ** order * math.sin(w * t + b + order * math.pi / 2)
            for F, w, b in zip(loads.F, loads.omega, loads.beta)]


def port_inputs(t):
    """F_cyl1, F_cyl2 with their first and second derivatives at t; K, C (held)."""
    F = (3e3 * math.sin(20 * t), -2e3 * math.cos(15 * t))
    dF = (6e4 * math.cos(20 * t), 3e4 * math.sin(15 * t))
    d2F = (-1.2e6 * math.sin(20 * t), 4.5e5 * math.cos(15 * t))
    return F, dF, d2F, (-2e6, -1e6), (-1e3, -2e3)


class Host:
    """An FMI 3.0 co-simulation host over fmpy's FMU3Slave with an intermediateUpdate callback:
    at each callback it sets the required variables to `values(time)` and records the call."""

    def __init__(self, fmi3_dir, required=(), values=None, callback=True, name="host"):
        self.log, self.calls, self.values, self.inside = Logged(), [], values, None
        self.fmu = FMU3Slave(guid=_token(fmi3_dir), unzipDirectory=str(fmi3_dir), modelIdentifier=native.MODEL,
                             instanceName=name)
        self.required = [VR[n] for n in required]
        self.statuses = []   # of the calls made inside the callbacks
        self.fmu.instantiate(loggingOn=True, logMessage=self.log,
                             intermediateUpdate=self._callback if callback else None,
                             requiredIntermediateVariables=self.required)

    def _callback(self, env, time, set_requested, get_allowed, step_finished, can_return_early, early, early_time):
        self.calls.append((time, bool(set_requested), bool(get_allowed), bool(step_finished),
                           bool(can_return_early)))
        try:
            if self.inside is not None:
                self.statuses.append(self.inside(self, time))
            elif self.values is not None:
                self.statuses.append(self.set(self.required, self.values(time)))
        except Exception as error:   # never across the C frames
            self.statuses.append(repr(error))

    def raw(self, function, *arguments):
        f = getattr(self.fmu.dll, function)
        f.restype = ctypes.c_int
        return f(ctypes.c_void_p(self.fmu.component), *arguments)

    def set(self, vrs, values):
        n = len(vrs)
        return self.raw("fmi3SetFloat64", (ctypes.c_uint32 * n)(*vrs), ctypes.c_size_t(n),
                        (ctypes.c_double * n)(*values), ctypes.c_size_t(n))

    def start(self, external=False):
        self.fmu.setFloat64([VR["rk4_max_step"]], [MAX_STEP])
        if external:
            self.fmu.setBoolean([VR["external_hydraulics"]], [True])
            self.fmu.setFloat64([VR[n] for n in PORT], list(PORT.values()))
        self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.exitInitializationMode()
        return self

    def step(self, t, size=H):
        flags = [ctypes.c_bool() for _ in range(3)]
        reached = ctypes.c_double()
        return self.raw("fmi3DoStep", ctypes.c_double(t), ctypes.c_double(size), ctypes.c_bool(True),
                        *map(ctypes.byref, flags), ctypes.byref(reached))

    def state(self):
        return self.fmu.getFloat64([VR[n] for n in STATE])


def run(host, inputs_at, steps=STEPS, external=False):
    """Set the inputs at each t_k (inputs_at(k, t) -> name -> value), step; the state after each."""
    host.start(external)
    rows = []
    for k in range(steps):
        t = k * H
        values = inputs_at(k, t)
        host.fmu.setFloat64([VR[n] for n in values], list(values.values()))
        host.step_start = t
        assert host.step(t) == OK, host.log.errors()
        rows.append(host.state())
    return rows


def harmonic_inputs(k, t):
    return dict(zip(LOADS, HarmonicLoads()(t)))


def port_step_inputs(k, t):
    F, _, _, K, C = port_inputs(t)
    return {**harmonic_inputs(k, t), "F_cyl1": F[0], "F_cyl2": F[1], "K_cyl1": K[0], "C_cyl1": C[0],
            "K_cyl2": K[1], "C_cyl2": C[1]}


def _range(rows):
    rows = np.asarray(rows)
    return np.maximum(rows.max(axis=0) - rows.min(axis=0), 1e-300)


# -- the model description ------------------------------------------------------------------------

def test_it_declares_intermediate_update_on_the_stage_inputs_only(native_fmi3_fmu):
    with zipfile.ZipFile(native_fmi3_fmu) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    assert root.find("CoSimulation").get("providesIntermediateUpdate") == "true"
    assert root.find("CoSimulation").get("canReturnEarlyAfterIntermediateUpdate") in (None, "false")
    marked = [v.get("name") for v in root.find("ModelVariables") if v.get("intermediateUpdate") == "true"]
    assert marked == RATED == ["f1", "f2", "f3", "f4", "F_cyl1", "F_cyl2"]


# -- the calls --------------------------------------------------------------------------------------

def test_the_callback_comes_at_every_stage_time_in_order_and_asks_for_inputs(fmi3_dir):
    host = Host(fmi3_dir, required=LOADS, values=lambda t: HarmonicLoads()(t))
    run(host, harmonic_inputs, steps=3)
    h = H / 2   # rk4_max_step: two substeps
    expected = [k * H + (j + 0.5 * c) * h for k in range(3) for j in range(2) for c in (1, 2)]
    assert [call[0] for call in host.calls] == pytest.approx(expected, rel=0, abs=1e-15)
    assert all(a < b for a, b in zip(host.calls, host.calls[1:]))
    assert {call[1:] for call in host.calls} == {(True, False, False, False)}   # set requested, nothing else
    assert host.statuses == [OK] * 12


@pytest.mark.parametrize("external", [False, True], ids=["loads", "loads-and-port"])
def test_the_fmi2_polynomial_set_in_intermediate_update_is_the_fmi2_answer(fmi3_dir, external):
    """The importer evaluates u(t_k) + tau (u' + tau u''/2) at tau = time - t_k: the core stepper's
    bits with those input derivatives (the FMI 2.0 FMUs' bits), to round-off in tau."""
    names = RATED if external else list(LOADS)

    def polynomial(time):
        t = host.step_start
        tau = time - t
        base, d1, d2 = list(HarmonicLoads()(t)), load_rates(t, 1), load_rates(t, 2)
        if external:
            F, dF, d2F, _, _ = port_inputs(t)
            base, d1, d2 = base + list(F), d1 + list(dF), d2 + list(d2F)
        return [u + tau * (a + 0.5 * tau * b) for u, a, b in zip(base, d1, d2)]

    host = Host(fmi3_dir, required=names, values=polynomial)
    ours = run(host, port_step_inputs if external else harmonic_inputs, external=external)

    params = ShearerParams(**PORT) if external else ShearerParams()
    stepper = HeldInputStepper(params, None, MAX_STEP, external_hydraulics=external, backend="python")
    port, core = PortReference(strokes_of(stepper.outputs)), []
    held = HeldInputStepper(params, None, MAX_STEP, external_hydraulics=external, backend="python")
    held_port, held_rows = PortReference(strokes_of(held.outputs)), []
    for k in range(STEPS):
        t = k * H
        loads, rates = HarmonicLoads()(t), [load_rates(t, 1), load_rates(t, 2)]
        if external:
            F, dF, d2F, K, C = port_inputs(t)
            port.step(stepper, t, H, loads, F, K, C, load_derivatives=rates, F_cyl_derivatives=[dF, d2F])
            held_port.step(held, t, H, loads, F, K, C)
        else:
            stepper.step(t, H, loads, load_derivatives=rates)
            held.step(t, H, loads)
        core.append(stepper.x)
        held_rows.append(held.x)
    scale = _range(core)
    error = np.max(np.abs(np.asarray(ours) - core) / scale)
    moved = np.max(np.abs(np.asarray(held_rows) - core) / scale)
    print(f"polynomial vs core: {error:.2e} of range; held vs core: {moved:.2e}")
    assert error <= 1e-12 and moved >= 1e-4, (error, moved)


def test_exact_loads_set_in_intermediate_update_are_the_continuous_load_solution(fmi3_dir):
    """The importer sets the harmonic loads themselves at each stage time: the FMU's RK4 is then
    shearer_core.simulate's (loads at the stage times), not the held-load one."""
    host = Host(fmi3_dir, required=LOADS, values=lambda t: HarmonicLoads()(t))
    ours = np.asarray(run(host, harmonic_inputs))
    result = simulate(ShearerParams(), HarmonicLoads(), STEPS * H, dt=MAX_STEP, every=round(H / MAX_STEP))
    continuous = np.hstack([result.q, result.qd])[1:]
    held = np.asarray(run(Host(fmi3_dir, name="held"), harmonic_inputs))
    scale = _range(continuous)
    error = np.max(np.abs(ours - continuous) / scale)
    held_error = np.max(np.abs(held - continuous) / scale)
    print(f"exact loads vs simulate: {error:.2e} of range; held: {held_error:.2e}")
    assert error <= 1e-12 and held_error >= 1e-4, (error, held_error)


@pytest.mark.parametrize("callback", [True, False], ids=["callback-no-variables", "no-callback"])
def test_without_required_variables_the_inputs_are_held_bit_for_bit(fmi3_dir, callback):
    plain = run(Host(fmi3_dir, name="plain", callback=False), harmonic_inputs, steps=40)
    host = Host(fmi3_dir, callback=callback, values=lambda t: [0.0] * 4)
    assert run(host, harmonic_inputs, steps=40) == plain
    assert host.calls == []


def test_inputs_not_set_in_an_update_keep_their_last_values(fmi3_dir):
    """FMI 3.0: 'If the importer does not provide a new value ..., the values set last remain.'
    Only f1 required and set: f2..f4 are held, f1 follows the importer."""
    def f1_only(time):
        return [HarmonicLoads()(time)[0]]

    host = Host(fmi3_dir, required=["f1"], values=f1_only)
    ours = run(host, harmonic_inputs, steps=60)
    # the same run with all four required: f1 set as above, f2..f4 to their values at t_k
    both = Host(fmi3_dir, name="f1-and-held", required=LOADS,
                values=lambda time: [HarmonicLoads()(time)[0], *HarmonicLoads()(both.step_start)[1:]])
    assert ours == run(both, harmonic_inputs, steps=60)
    assert host.fmu.getFloat64([VR["f1"]])[0] == HarmonicLoads()(60 * H)[0]   # the last value set stays


# -- refusals ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("name, words", [
    ("K_cyl1", "K_cyl1 (value reference"), ("theta", "theta (value reference"), ("k1", "k1 (value reference"),
    (None, "is no variable of")])
def test_a_variable_that_cannot_be_intermediate_is_refused_at_instantiation(fmi3_dir, name, words):
    log = Logged()
    fmu = FMU3Slave(guid=_token(fmi3_dir), unzipDirectory=str(fmi3_dir), modelIdentifier=native.MODEL,
                    instanceName="refused")
    with pytest.raises(Exception):
        fmu.instantiate(loggingOn=True, logMessage=log, intermediateUpdate=lambda *a: None,
                        requiredIntermediateVariables=[VR["f1"], VR[name] if name else 10 ** 6])
    assert words in log.errors(), log.errors()


def test_required_variables_without_a_callback_are_refused(fmi3_dir):
    log = Logged()
    fmu = FMU3Slave(guid=_token(fmi3_dir), unzipDirectory=str(fmi3_dir), modelIdentifier=native.MODEL,
                    instanceName="no-callback")
    with pytest.raises(Exception):
        fmu.instantiate(loggingOn=True, logMessage=log, requiredIntermediateVariables=[VR["f1"]])
    assert "intermediateUpdate is NULL" in log.errors()


def _inside(fmi3_dir, action, required=("f1", "f2")):
    """One step of a host whose callback does `action` (host, time) -> status."""
    host = Host(fmi3_dir, required=required, name="inside").start()
    host.inside = action
    host.fmu.setFloat64([VR[n] for n in LOADS], list(HarmonicLoads()(0.0)))
    before = host.state()
    host.step_start = 0.0
    return host, host.step(0.0), before


def _in_terminated(host):
    return host.raw("fmi3DoStep", ctypes.c_double(0.0), ctypes.c_double(H), ctypes.c_bool(True),
                    *(ctypes.byref(ctypes.c_bool()) for _ in range(3)), ctypes.byref(ctypes.c_double()))


def test_setting_a_variable_not_required_is_an_error_that_ends_the_step(fmi3_dir):
    host, status, before = _inside(fmi3_dir, lambda h, t: h.set([VR["f3"]], [1e4]))
    assert host.statuses[0] == ERROR and status == ERROR
    assert "f3 is not among the requiredIntermediateVariables" in host.log.errors()
    assert "ended by the intermediate update at t = 0.00025 s" in host.log.errors()
    assert _in_terminated(host) == ERROR and "not allowed in state terminated" in host.log.errors()
    assert host.state() == before


def test_setting_time_in_intermediate_update_is_refused_as_time(fmi3_dir):
    """time is a variable (the independent one): refused by name, as outside the update."""
    from shearer_host.native_description import TIME_VR

    host, status, before = _inside(fmi3_dir, lambda h, t: h.set([TIME_VR], [0.0]))
    assert host.statuses[0] == ERROR and status == ERROR
    assert "fmi3SetFloat64: time (the independent variable) cannot be set" in host.log.errors()
    assert "no variable of" not in host.log.errors()
    assert host.state() == before


# The typed gets and sets share these checks (fmi3_shearer.c: readable_arrays, settable_arrays).
@pytest.mark.parametrize("function, name, c_type", [("fmi3GetFloat64", "theta", ctypes.c_double),
                                                    ("fmi3GetBoolean", "external_hydraulics", ctypes.c_bool)])
def test_reading_in_intermediate_update_is_refused(fmi3_dir, function, name, c_type):
    def read(h, t):
        value = c_type()
        return h.raw(function, (ctypes.c_uint32 * 1)(VR[name]), ctypes.c_size_t(1), ctypes.byref(value),
                     ctypes.c_size_t(1))
    host, status, _ = _inside(fmi3_dir, read)
    assert host.statuses[0] == ERROR and status == ERROR
    assert f"{function}: no intermediate outputs (intermediateVariableGetAllowed = false)" in host.log.errors()


def test_setting_a_boolean_in_intermediate_update_is_refused(fmi3_dir):
    def write(h, t):
        return h.raw("fmi3SetBoolean", (ctypes.c_uint32 * 1)(VR["external_hydraulics"]), ctypes.c_size_t(1),
                     (ctypes.c_bool * 1)(True), ctypes.c_size_t(1))
    host, status, before = _inside(fmi3_dir, write)
    assert host.statuses[0] == ERROR and status == ERROR
    assert ("fmi3SetBoolean: external_hydraulics is not among the requiredIntermediateVariables"
            in host.log.errors())
    assert host.state() == before


@pytest.mark.parametrize("function", ["fmi3FreeInstance", "fmi3Terminate", "fmi3Reset", "fmi3GetFMUState",
                                      "fmi3DoStep"])
def test_calls_that_would_pull_the_instance_from_under_its_step_are_refused(fmi3_dir, function):
    state = ctypes.c_void_p()
    arguments = {"fmi3GetFMUState": (ctypes.byref(state),),
                 "fmi3DoStep": (ctypes.c_double(0.0), ctypes.c_double(H), ctypes.c_bool(True),
                                *(ctypes.byref(ctypes.c_bool()) for _ in range(3)), ctypes.byref(ctypes.c_double()))
                 }.get(function, ())
    host, status, before = _inside(fmi3_dir, lambda h, t: h.raw(function, *arguments))
    assert status == ERROR, host.log.errors()
    assert f"{function} is not allowed in state intermediateUpdateMode" in host.log.errors()
    assert len(host.calls) == 1 and host.state() == before   # the step ended at its first update
    host.fmu.freeInstance()   # and the instance is still there to free


@pytest.mark.parametrize("function", ["fmi3FreeInstance", "fmi3Reset", "fmi3SetFMUState", "fmi3GetFloat64"])
def test_after_a_refusal_in_the_callback_nothing_terminated_allows_runs_under_the_step(fmi3_dir, function):
    """FMI 3.0: an fmi3Error terminates the instance, and terminated allows fmi3FreeInstance,
    fmi3Reset, fmi3SetFMUState and reads. Inside the callback the instance stays in
    intermediateUpdateMode until it returns: they are refused there, and the step then ends
    with fmi3Error, the instance terminated (and freed later without harm)."""
    saved = {}

    def refused_then(h, t):
        first = h.set([VR["f3"]], [1e4])   # not required: fmi3Error
        arguments = {"fmi3SetFMUState": (saved["state"],),
                     "fmi3GetFloat64": ((ctypes.c_uint32 * 1)(VR["theta"]), ctypes.c_size_t(1),
                                        ctypes.byref(ctypes.c_double()), ctypes.c_size_t(1))}.get(function, ())
        return first, h.raw(function, *arguments)

    host = Host(fmi3_dir, required=("f1", "f2"), name="after-refusal").start()
    state = ctypes.c_void_p()
    assert host.raw("fmi3GetFMUState", ctypes.byref(state)) == OK
    saved["state"] = state
    host.inside = refused_then
    before = host.state()
    status = host.step(0.0)
    assert status == ERROR and len(host.calls) == 1
    if function != "fmi3FreeInstance":
        assert host.statuses[0] == (ERROR, ERROR), host.statuses
    words = (f"{function}: no intermediate outputs" if function == "fmi3GetFloat64"
             else f"{function} is not allowed in state intermediateUpdateMode")
    assert words in host.log.errors(), host.log.errors()
    assert _in_terminated(host) == ERROR and "not allowed in state terminated" in host.log.errors()
    assert host.state() == before
    assert host.raw("fmi3Reset") == OK   # now, after the step: terminated allows it
    host.fmu.freeInstance()


def test_the_updates_never_pass_the_steps_end(fmi3_dir):
    """n (H / n) can round past H (7e-3 in 3 substeps): the last update is at t_k + H itself."""
    host = Host(fmi3_dir, required=LOADS, values=lambda t: HarmonicLoads()(t))
    host.fmu.setFloat64([VR["rk4_max_step"]], [7e-3 / 3])
    host.fmu.enterInitializationMode(startTime=0.0)
    host.fmu.exitInitializationMode()
    ends = []
    for k in range(5):
        t = k * 7e-3
        host.step_start = t
        assert host.step(t, 7e-3) == OK, host.log.errors()
        ends.append(t + 7e-3)
    times = [call[0] for call in host.calls]
    assert len(times) == 5 * 6 and all(a < b for a, b in zip(times, times[1:]))
    for k, end in enumerate(ends):
        step = times[6 * k:6 * k + 6]
        assert k * 7e-3 < step[0] and step[-1] == end and max(step) <= end, (k, step, end)
    assert (2 + 0.5 * 2) * (7e-3 / 3) > 7e-3   # the case this test is for: the last stage's tau rounds past H


def test_a_nan_set_in_intermediate_update_is_refused_by_name_and_time(fmi3_dir):
    def nan_later(h, t):
        return h.set([VR["f1"], VR["f2"]], [1e4, math.nan if t > 5e-4 else 2e4])
    host, status, before = _inside(fmi3_dir, nan_later)
    assert status == DISCARD and host.statuses[:2] == [OK, OK]
    discarded = [text for level, text in host.log.lines if level == DISCARD]
    assert discarded == ["input f2 (set in the intermediate update at t = 0.00075 s) = nan is not finite; "
                         "step refused, state unchanged"], host.log.lines
    assert host.state() == before
    assert host.fmu.getFloat64([native.TIME_VR])[0] == 0.0   # not advanced: the step can be retried


# -- a C host without Python ------------------------------------------------------------------------

@pytest.mark.parametrize("preset", PRESET_NAMES)
def test_a_c_host_gets_the_python_hosts_bits(c_host, fmi3_dir, preset, tmp_path):
    """case_host's fmi3iu mode (the 30 s case, its callback setting f1..f4 to the case's
    interpolant in C) against this module's Host doing the same calls and arithmetic."""
    from test_wine import N_STEPS, fmu_case, run_host
    from shearer_core.params import PRESETS
    from test_wine import _loads

    ours = run_host(c_host, ["fmi3iu", fmi3_dir / LINUX.binary(native.MODEL, 3), _token(fmi3_dir)],
                    fmu_case(preset), tmp_path / "c")
    loads = _loads()
    at = {"k": 0}

    def interpolant(time):
        k = at["k"]
        row, after = loads[k], loads[k + 1] if k + 1 < N_STEPS else loads[k]
        s = (time - k * H) / H
        return [float(row[i] + s * (after[i] - row[i])) for i in range(4)]

    host = Host(fmi3_dir, required=LOADS, values=interpolant, name="python")
    changes = PRESETS[preset]
    if changes:
        host.fmu.setFloat64([VR[n] for n in changes], list(changes.values()))
    host.fmu.enterInitializationMode(startTime=0.0, stopTime=N_STEPS * H)
    host.fmu.setFloat64([VR[n] for n in LOADS], [float(v) for v in loads[0]])
    host.fmu.exitInitializationMode()
    vrs = [VR[v.name] for v in OUTPUTS]
    rows = [host.fmu.getFloat64(vrs)]
    for k in range(N_STEPS):
        at["k"] = k
        host.fmu.setFloat64([VR[n] for n in LOADS], [float(v) for v in loads[k]])
        assert host.step(k * H) == OK, host.log.errors()
        rows.append(host.fmu.getFloat64(vrs))
    assert ours.tobytes() == np.asarray(rows).tobytes()


# -- a C host against the rules, and valgrind -------------------------------------------------------

@pytest.fixture(scope="module")
def iu_host(fmi3_dir, tmp_path_factory):
    """tests/fmu/iu_host.c compiled against the FMU's sources/ (its FMI 3.0 headers)."""
    from shearer_host import toolchain
    host = tmp_path_factory.mktemp("iu_host") / "iu_host"
    subprocess.run([*toolchain.compiler(LINUX), "-O1", "-g", "-std=c99", "-Wall", "-Wextra", "-Werror",
                    f"-I{fmi3_dir / 'sources'}", str(Path(__file__).with_name("iu_host.c")), "-o", str(host),
                    "-ldl", "-lm"], check=True)
    return host, fmi3_dir / LINUX.binary(native.MODEL, 3), _token(fmi3_dir)


def test_a_c_host_breaking_the_rules_in_the_callback_gets_the_refusals(iu_host):
    host, binary, token = iu_host
    done = subprocess.run([str(host), str(binary), token], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.startswith("ok "), done.stdout + done.stderr


@pytest.mark.valgrind
def test_valgrind_memcheck_is_clean_when_the_callback_breaks_the_rules(iu_host):
    """The same host under valgrind: a free, reset, restore or terminate inside the callback
    (after a refused call) touches no freed memory, and nothing leaks."""
    require_tool("valgrind", "the intermediate update's memory is checked by the host's own run only")
    host, binary, token = iu_host
    done = subprocess.run(["valgrind", "-q", "--error-exitcode=99", "--leak-check=full",
                           "--errors-for-leak-kinds=definite,indirect", str(host), str(binary), token],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0 and done.stdout.startswith("ok "), done.stdout[-2000:] + done.stderr[-4000:]
