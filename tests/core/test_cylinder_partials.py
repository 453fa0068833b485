"""HydraulicCylinder's exact partial derivatives (issue 18 item 3): the laws' output_partials
against central differences of the laws themselves, and the slave's
fmi_get_directional_derivative (the shim channel's method) against differences of its own
outputs, called directly in Python. Through fmpy: tests/host/test_cylinder_directional.py."""
from __future__ import annotations

import math

import pytest

from fmu_tools import fmu_src_module
from shearer_core.hydraulics import Chamber, CylinderStepper, SpringDamper

LAWS = [SpringDamper(), SpringDamper(k=3e6, c=500.0), Chamber(), Chamber(lambda_s=0.0, V0=0.004, c_v=300.0)]


def _outputs(law, state, s, s_dot):
    return {"F_cyl": law.force(state, s, s_dot), "p": law.pressure(state, s) if isinstance(law, Chamber)
            else 0.0, "K_cyl": law.impedance(state, s)[0], "C_cyl": law.impedance(state, s)[1]}


@pytest.mark.parametrize("law", LAWS, ids=repr)
@pytest.mark.parametrize("s, s_dot", [(0.0, 0.0), (0.012, -0.3), (-0.02, 0.05)])
def test_output_partials_equal_central_differences(law, s, s_dot):
    """Relative 1e-8 of each output's scale (differences of 1e-6 m and 1e-4 m/s)."""
    state = (law.initial_state()[0] * 1.01,) if law.initial_state() else ()
    partials = law.output_partials(state, s)
    for column, (ds, dv) in enumerate(((1e-6, 0.0), (0.0, 1e-4))):
        plus, minus = _outputs(law, state, s + ds, s_dot + dv), _outputs(law, state, s - ds, s_dot - dv)
        for name in ("F_cyl", "p", "K_cyl", "C_cyl"):
            difference = (plus[name] - minus[name]) / (2 * (ds + dv))
            scale = max(abs(difference), abs(partials[name][column]), 1.0)
            assert abs(partials[name][column] - difference) <= 1e-8 * scale, (name, column, partials, difference)


def test_partials_refuse_a_stroke_outside_the_law():
    stepper = CylinderStepper(Chamber())
    with pytest.raises(ValueError, match="chamber volume"):
        stepper.partials(-Chamber().V0 / Chamber().A - 0.01)
    with pytest.raises(ValueError, match="s"):
        stepper.partials(math.nan)


# -- the slave, directly ----------------------------------------------------------------------

@pytest.fixture(scope="module")
def slave_class():
    return fmu_src_module("hydraulic_cylinder_fmu")


def _slave(module, **values):
    slave = module.HydraulicCylinder(instance_name="partials")
    for name, value in values.items():
        slave._real[module._TABLE.vr[name]] = value
    return slave


def test_slave_declares_directional_derivatives(slave_class):
    assert slave_class.HydraulicCylinder.FMI_CAPABILITIES.get("providesDirectionalDerivative") == "true"


@pytest.mark.parametrize("mode2", [False, True])
def test_slave_directional_derivative_equals_differences_of_its_outputs(slave_class, mode2):
    """After initialization and a step: (d F_cyl, p, K_cyl, C_cyl / d s, s_dot) seeded, against
    the outputs of the law evaluated at the slave's own state (differences in s, s_dot)."""
    m = slave_class
    slave = _slave(m, s=0.004, s_dot=0.2)
    slave._other[m._TABLE.vr["pressure_dynamics"]] = mode2
    slave.exit_initialization_mode()
    assert slave.do_step(0.0, 1e-3)
    slave._real[m._S], slave._real[m._S_DOT] = 0.0046, -0.1
    stepper = slave._stepper
    unknowns = [m._F_CYL, m._P, m._K_CYL, m._C_CYL]
    scale = {"F_cyl": 1e6, "p": 1e7, "K_cyl": 1e6, "C_cyl": 1e3}
    h = 1e-6
    for seed in ([1.0, 0.0], [0.0, 1.0], [0.7, -2.0]):
        got = slave.fmi_get_directional_derivative(unknowns, [m._S, m._S_DOT], seed)
        plus = _outputs(stepper.law, stepper.state, 0.0046 + h * seed[0], -0.1 + h * seed[1])
        minus = _outputs(stepper.law, stepper.state, 0.0046 - h * seed[0], -0.1 - h * seed[1])
        for value, name in zip(got, ("F_cyl", "p", "K_cyl", "C_cyl")):
            difference = (plus[name] - minus[name]) / (2 * h)
            assert abs(value - difference) <= 1e-8 * scale[name], (name, seed, value, difference)
        assert got[0] == pytest.approx(seed[0] * stepper.law.impedance(stepper.state, 0.0046)[0]
                                       + seed[1] * stepper.law.impedance(stepper.state, 0.0046)[1], rel=1e-15)


def test_slave_directional_derivative_before_initialization_uses_the_values_set(slave_class):
    m = slave_class
    slave = _slave(m, k=3e6, c=700.0)
    assert slave.fmi_get_directional_derivative([m._F_CYL], [m._S, m._S_DOT], [1.0, 1.0]) == [-3e6 - 700.0]


@pytest.mark.parametrize("unknowns, knowns, seed, said", [
    ("F_cyl", "k", [1.0], "directional derivative by k (value reference"),
    ("s", "s", [1.0], "directional derivative of s (value reference"),
    ("F_cyl", "s", [1.0, 2.0], "2 seed values for 1 knowns"),
    ("F_cyl", 999, [1.0], "value reference 999 (no such variable)"),
])
def test_slave_directional_derivative_refuses_by_name(slave_class, unknowns, knowns, seed, said):
    m = slave_class
    vr = lambda n: n if isinstance(n, int) else m._TABLE.vr[n]   # noqa: E731
    with pytest.raises(ValueError, match=__import__("re").escape(said)):
        _slave(m).fmi_get_directional_derivative([vr(unknowns)], [vr(knowns)], seed)


def test_slave_directional_derivative_refuses_invalid_parameters_and_strokes(slave_class):
    m = slave_class
    bad = _slave(m, A=-1.0)
    bad._other[m._TABLE.vr["pressure_dynamics"]] = True
    with pytest.raises(ValueError, match="A"):
        bad.fmi_get_directional_derivative([m._F_CYL], [m._S], [1.0])
    far = _slave(m, s=50.0)
    with pytest.raises(ValueError, match="s"):
        far.fmi_get_directional_derivative([m._F_CYL], [m._S], [1.0])
