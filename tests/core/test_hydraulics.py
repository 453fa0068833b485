"""Hydraulic cylinder laws: closed forms, RK4 order, small-signal equivalence with
k3, c3, refused steps, and the explicit coupling's convergence to the internal model."""
from __future__ import annotations

import math

import pytest
from scipy.integrate import solve_ivp

from cosim_tools import coupling_error, jacobi_run
from shearer_core import ShearerParams
from shearer_core.hydraulics import Chamber, CylinderStepper, SpringDamper
from shearer_core.stepper import StepError


def _pressure_ode(law, p0, s0, s_dot, H):
    """p after H from the pressure ODE itself (not the z form the stepper integrates)."""
    solution = solve_ivp(lambda t, p: [law.p_dot(p[0], s0 + t * s_dot, s_dot)], (0.0, H), [p0],
                         method="DOP853", rtol=1e-13, atol=1e-6)
    return solution.y[0, -1]


# -- the chamber against the pressure ODE -------------------------------------------------

@pytest.mark.parametrize("lambda_s", [0.0, 2.0])
def test_chamber_pressure_solves_the_pressure_ode_along_the_extrapolated_stroke(lambda_s):
    """Fed a stroke that is linear over each step (what the stepper assumes), the chamber's
    pressure is the solution of dp/dt = beta_e / V (G (p_s - p) - A s_dot)."""
    law = Chamber(lambda_s=lambda_s)
    stepper = CylinderStepper(law, max_step=1e-3)
    s, p = 0.0, law.p_s
    for k in range(100):
        s_dot = 0.05 * math.sin(0.3 * k)
        p = _pressure_ode(law, p, s, s_dot, 2e-3)
        stepper.step(k * 2e-3, 2e-3, s, s_dot)
        s += 2e-3 * s_dot
    assert stepper.p == pytest.approx(p, rel=1e-11)
    assert stepper.F_cyl == pytest.approx(law.A * (p - law.p_s) - law.c_v * s_dot, rel=1e-8)
    assert abs(p - law.p_s) > 1e3                # the stroke really moved the pressure


def test_held_stroke_pressure_relaxes_to_supply_exponentially():
    """s_dot = 0: p - p_s decays with rate beta_e G / V(s)."""
    law = Chamber(lambda_s=5.0)
    stepper = CylinderStepper(law, max_step=1e-3)
    stepper.state = (law.p_s + 2e5,)              # z, i.e. p at s = 0
    s = 0.01
    p0 = law.pressure(stepper.state, s)
    for k in range(100):
        stepper.step(k * 1e-2, 1e-2, s, 0.0)
    rate = law.beta_e * law.G / law.volume(s)
    assert stepper.p - law.p_s == pytest.approx((p0 - law.p_s) * math.exp(-rate * 1.0), rel=1e-9)


def test_chamber_substeps_converge_with_fourth_order():
    law = Chamber(lambda_s=50.0)                  # a fast supply, so the step error is visible
    s0, s_dot, H = 0.01, -0.3, 0.02
    exact = _pressure_ode(law, law.pressure(law.initial_state(), s0), s0, s_dot, H)
    pressures = [law.pressure(law.advance(law.initial_state(), s0, s_dot, H, n), s0 + H * s_dot)
                 for n in (4, 8, 16, 32)]
    errors = [abs(p - exact) for p in pressures]
    orders = [math.log2(a / b) for a, b in zip(errors, errors[1:])]
    assert all(3.8 < order < 4.35 for order in orders), (errors, orders)


def test_small_strokes_make_the_closed_chamber_the_papers_spring_damper():
    """k = beta_e A^2 / V0, c = c_v: the defaults equal k3, c3 up to the log law's A s / V0."""
    params = ShearerParams()
    chamber = Chamber(lambda_s=0.0)
    assert chamber.k_linear == pytest.approx(params.k3, rel=1e-12)
    amplitude = 1e-4
    a = CylinderStepper(chamber, max_step=1e-3)
    b = CylinderStepper(SpringDamper(params.k3, chamber.c_v), max_step=1e-3)
    worst, peak = 0.0, 0.0
    for k in range(500):
        t = k * 1e-3
        s, s_dot = amplitude * math.sin(30 * t), 30 * amplitude * math.cos(30 * t)
        a.step(t, 1e-3, s, s_dot)
        b.step(t, 1e-3, s, s_dot)
        worst, peak = max(worst, abs(a.F_cyl - b.F_cyl)), max(peak, abs(b.F_cyl))
    bound = chamber.A * amplitude / chamber.V0          # relative size of the ln nonlinearity
    assert worst / peak < bound
    assert worst / peak > bound / 100                   # and the nonlinearity is there


def test_spring_damper_output_is_the_force_at_the_end_of_the_step():
    law = SpringDamper(k=3e5, c=200.0)
    stepper = CylinderStepper(law, s=0.002, s_dot=0.1)
    assert stepper.F_cyl == -(3e5 * 0.002 + 200.0 * 0.1)
    stepper.step(0.0, 0.01, 0.002, 0.1)                  # s extrapolated to 0.003 at t = 0.01
    assert stepper.F_cyl == pytest.approx(-(3e5 * 0.003 + 200.0 * 0.1), rel=1e-15)
    assert stepper.time == 0.01


# -- refused steps and parameters ---------------------------------------------------------

@pytest.mark.parametrize("s, s_dot, message", [
    (-0.35, 0.0, "chamber volume"),                        # V0 + A s < 0
    (0.0, -2.0, "chamber volume"),                         # empties during the step
    (math.nan, 0.0, "input s = nan"),
    (0.0, math.inf, "input s_dot = inf"),
])
def test_a_refused_chamber_step_names_the_problem_and_keeps_the_state(s, s_dot, message):
    stepper = CylinderStepper(Chamber(), max_step=1e-3)
    stepper.step(0.0, 1e-3, 0.0, 0.01)
    before = stepper.get_state()
    with pytest.raises(StepError, match=message):
        stepper.step(1e-3, 0.2, s, s_dot)
    assert stepper.get_state() == before


def test_cavitation_is_refused():
    stepper = CylinderStepper(Chamber(lambda_s=0.0, p_s=1e5), max_step=1e-3)
    with pytest.raises(StepError, match="cavitation"):
        stepper.step(0.0, 0.01, 0.0, 0.5)


def test_step_at_the_wrong_time_is_refused():
    stepper = CylinderStepper(SpringDamper())
    with pytest.raises(StepError, match="cylinder is at t = 0.0"):
        stepper.step(0.5, 1e-3, 0.0, 0.0)


@pytest.mark.parametrize("law, kwargs, name", [
    (Chamber, {"A": 0.0}, "A"), (Chamber, {"V0": -1.0}, "V0"), (Chamber, {"lambda_s": -1.0}, "lambda_s"),
    (Chamber, {"beta_e": math.nan}, "beta_e"), (SpringDamper, {"k": -1.0}, "k"),
])
def test_invalid_parameters_are_named(law, kwargs, name):
    with pytest.raises(ValueError, match=f"parameter {name} ="):
        law(**kwargs)


# -- explicit coupling against the internal k3, c3 model ------------------------------------

def test_explicit_cylinder_coupling_converges_to_the_internal_model_with_first_order():
    """The cylinder's force lags the stroke by about H/2 (held rate, zero-order hold on the
    shearer side): a first-order coupling error, which halves with H."""
    params = ShearerParams()
    law = SpringDamper(params.k3, params.c3)
    steps = (1e-3, 5e-4, 2.5e-4)
    errors = [coupling_error(jacobi_run(H, 1.0, law), jacobi_run(H, 1.0)) for H in steps]
    orders = [math.log2(a / b) for a, b in zip(errors, errors[1:])]
    assert all(0.9 < order < 1.25 for order in orders), (errors, orders)
    assert errors[-1] < 0.05
