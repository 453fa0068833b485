"""The port's estimate of a foreign cylinder's K and C (shearer_host.engines._impedance):
by fmi2GetDirectionalDerivative when the FMU declares it, by differences through its state
otherwise, and the two agree to the differences' accuracy.

In Python: engines' own functions on the HydraulicCylinder slave behind a small adapter that
makes the slave's methods look like fmpy's FMU2Slave (what the shim's channel does in C).
Through fmpy and the built FMUs: tests/host/test_cosim_coupling.py (the port by directional
derivatives against the port by differences)."""
from __future__ import annotations

import pytest

from fmu_tools import fmu_src_module
from shearer_host import engines

SPEC = engines.FOREIGN_CYLINDERS["cylinder_left"]
DT = 1e-3
# differences against the exact derivatives, relative: the probe step moves C by K x probe
# (2e6 N/m x 1e-9 s = 2e-3 of 1000 N.s/m, 2e-6) and K by the chamber's z over the probe
K_AGREE, C_AGREE = 1e-9, 4e-6   # measured 1.3e-10 (mode 2) and 2.0e-6


@pytest.fixture(scope="module")
def slave_module():
    return fmu_src_module("hydraulic_cylinder_fmu")


class _SlaveAsFmu:
    """The slave's methods under fmpy's FMU2Slave names (those engines._impedance calls)."""

    def __init__(self, slave):
        self.slave = slave

    def getFMUstate(self):
        return self.slave._get_fmu_state()

    def setFMUstate(self, state):
        self.slave._set_fmu_state(state)

    def freeFMUstate(self, state):
        pass

    def doStep(self, currentCommunicationPoint, communicationStepSize):
        assert self.slave.do_step(currentCommunicationPoint, communicationStepSize)

    def getDirectionalDerivative(self, vUnknown_ref, vKnown_ref, dvKnown):
        return self.slave.fmi_get_directional_derivative(list(vUnknown_ref), list(vKnown_ref), list(dvKnown))


class _Instance:
    """engines._Instance's interface over a slave."""

    def __init__(self, module, slave, provides):
        self.module, self.fmu = module, _SlaveAsFmu(slave)
        self.variables = {name: type("V", (), {"valueReference": vr}) for name, vr in module._TABLE.vr.items()}
        self.provides_directional_derivative = provides

    def set(self, name, value):
        self.fmu.slave._real[self.module._TABLE.vr[name]] = float(value)

    def get_real(self, name):
        return self.fmu.slave._real[self.module._TABLE.vr[name]]


def _running_cylinder(module, mode2=True):
    slave = module.HydraulicCylinder(instance_name="foreign")
    slave._other[module._TABLE.vr["pressure_dynamics"]] = mode2
    slave._real[module._S], slave._real[module._S_DOT] = 0.003, 0.15
    slave.exit_initialization_mode()
    for k in range(20):   # the chamber's oil state away from its start
        assert slave.do_step(k * DT, DT)
    slave._real[module._S], slave._real[module._S_DOT] = 0.0061, -0.08   # the next strokes handed over
    return slave


@pytest.mark.parametrize("mode2", [False, True])
def test_directional_estimate_equals_the_differences_to_their_accuracy(slave_module, mode2):
    m = slave_module
    slave = _running_cylinder(m, mode2)
    before = slave._get_fmu_state()
    directional = engines._impedance(_Instance(m, slave, True), SPEC, 20 * DT, DT, engines.DIFFERENCES)
    differences = engines._impedance(_Instance(m, slave, False), SPEC, 20 * DT, DT, engines.DIFFERENCES)
    forced = engines._impedance(_Instance(m, slave, True), SPEC, 20 * DT, DT, engines.DIFFERENCES,
                                "differences")
    assert forced == differences                       # "differences" overrides a declared capability
    law, state = slave._stepper.law, slave._stepper.state
    assert directional == law.impedance(state, 0.0061)  # exact: the law's own K, C at the inputs
    (K, C), (K_fd, C_fd) = directional, differences
    print(f"mode2={mode2}: K {K!r} vs {K_fd!r} ({abs(K_fd / K - 1):.1e}), C {C!r} vs {C_fd!r} "
          f"({abs(C_fd / C - 1):.1e})")
    assert abs(K_fd - K) <= K_AGREE * abs(K) and abs(C_fd - C) <= C_AGREE * abs(C)
    assert slave._get_fmu_state() == before            # neither estimate moved the cylinder


def test_the_master_refuses_an_unknown_estimate_before_loading_anything():
    with pytest.raises(ValueError, match="estimate must be one of"):
        engines.fmpy_master("no-such.ssp", 2 * DT, DT, ["shearer.u"], foreign_impedance=engines.FOREIGN_CYLINDERS,
                            estimate="exact")
