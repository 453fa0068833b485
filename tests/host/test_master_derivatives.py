"""The Jacobi master's hand-on of output derivatives (shearer_host.engines: derivative_plan,
hand_on_derivatives, _jacobi), against FMU objects that record the FMI calls they get."""
from __future__ import annotations

from types import SimpleNamespace

import pytest

from shearer_host import engines


class RecordingFMU:
    """The FMU2Slave calls _jacobi makes. A source's output y = 1 + 2 t + 3 t^2 (its exact
    derivatives 2 + 6 t and 6) at its time; every call is appended to `calls`."""

    def __init__(self, name, calls):
        self.name, self.calls, self.time, self.values = name, calls, 0.0, {}

    def __getattr__(self, method):          # life-cycle calls: recorded, nothing else
        return lambda *args, **kwargs: self.calls.append((self.name, method))

    def doStep(self, currentCommunicationPoint, communicationStepSize):
        self.calls.append((self.name, "doStep", currentCommunicationPoint))
        self.time = currentCommunicationPoint + communicationStepSize

    def getReal(self, vrs):
        t = self.time
        return [1 + 2 * t + 3 * t * t if vr == 0 else self.values.get(vr, 0.0) for vr in vrs]

    def setReal(self, vrs, values):
        self.calls.append((self.name, "setReal", tuple(vrs), tuple(values)))
        self.values.update(zip(vrs, values))

    def setBoolean(self, vrs, values):
        self.calls.append((self.name, "setBoolean", tuple(vrs)))

    def getRealOutputDerivatives(self, vrs, orders):
        self.calls.append((self.name, "getRealOutputDerivatives", tuple(vrs), tuple(orders)))
        t = self.time
        return [(2 + 6 * t) if k == 1 else 6.0 for k in orders]

    def setRealInputDerivatives(self, vrs, orders, values):
        self.calls.append((self.name, "setRealInputDerivatives", tuple(vrs), tuple(orders), tuple(values)))


def _instance(name, calls, max_order=0, interpolates=False, variables=("y", "u", "flag")):
    instance = engines._Instance.__new__(engines._Instance)
    kinds = {"flag": "Boolean"}
    instance.name, instance.fmu = name, RecordingFMU(name, calls)
    instance.variables = {v: SimpleNamespace(valueReference=i, type=kinds.get(v, "Real"))
                          for i, v in enumerate(variables)}
    instance.max_output_order, instance.interpolates = max_order, interpolates
    return instance


def _system(source_order=2, interpolates=True):
    calls = []
    inst = {"load": _instance("load", calls, source_order), "shearer": _instance("shearer", calls, 0, interpolates)}
    links = [("load", "y", "shearer", "u"), ("load", "flag", "shearer", "flag")]
    return calls, inst, links


@pytest.mark.parametrize("source_order, interpolates, cap, expected", [
    (2, True, 2, 2), (2, True, 1, 1), (1, True, 2, 1), (2, True, 0, None),
    (0, True, 2, None), (2, False, 2, None)])
def test_derivative_plan_takes_the_order_both_sides_allow(source_order, interpolates, cap, expected):
    _, inst, links = _system(source_order, interpolates)
    plan = engines.derivative_plan(inst, links, cap)
    assert plan == ([] if expected is None else [("load", "y", "shearer", "u", expected)])   # never the Boolean


@pytest.mark.parametrize("cap", [1, 2])
def test_each_step_gets_the_value_then_its_derivatives_at_the_communication_point(cap):
    calls, inst, links = _system()
    H, n = 0.25, 4
    engines._jacobi(inst, links, {}, n, H, ["shearer.u"], False, plan=engines.derivative_plan(inst, links, cap))
    steps = [i for i, c in enumerate(calls) if c[:2] == ("shearer", "doStep")]
    assert len(steps) == n
    exit_init = calls.index(("shearer", "exitInitializationMode"))
    assert not any("Derivatives" in c[1] for c in calls[:exit_init])     # none in initialization mode
    for k, at in enumerate(steps):
        t = k * H
        since = calls[(steps[k - 1] if k else exit_init):at]
        values = [c for c in since if c[:2] == ("shearer", "setReal")]
        given = [c for c in since if c[1] == "setRealInputDerivatives"]
        assert values[-1][3] == (1 + 2 * t + 3 * t * t,) and len(given) == 1
        assert since.index(values[-1]) < since.index(given[0])          # after the value, which resets it
        expected = ((1,), (1,), (2 + 6 * t,)) if cap == 1 else ((1, 1), (1, 2), (2 + 6 * t, 6.0))
        assert given[0][2:] == expected                                  # input u (vr 1), orders, values


def test_held_inputs_make_no_derivative_calls():
    calls, inst, links = _system()
    engines._jacobi(inst, links, {}, 3, 0.5, ["shearer.u"], False, plan=engines.derivative_plan(inst, links, 0))
    assert not any("Derivatives" in c[1] for c in calls)
    calls, inst, links = _system()
    engines._jacobi(inst, links, {}, 3, 0.5, ["shearer.u"], True, plan=engines.derivative_plan(inst, links, 2))
    first_step = calls.index(("shearer", "doStep", 0.0))
    assert not any("Derivatives" in c[1] for c in calls[:first_step])   # fmpy.ssp's zeroed step: none
    assert any("Derivatives" in c[1] for c in calls[first_step:])
