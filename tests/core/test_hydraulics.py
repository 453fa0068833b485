"""Hydraulic cylinder laws: closed forms, RK4 order, small-signal equivalence with
k3, c3, refused steps, and the explicit coupling's convergence to the internal model."""
from __future__ import annotations

import math

import pytest
from scipy.integrate import solve_ivp

from compare import peak_relative_error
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
    log, spring = [], []
    for k in range(500):
        t = k * 1e-3
        s, s_dot = amplitude * math.sin(30 * t), 30 * amplitude * math.cos(30 * t)
        a.step(t, 1e-3, s, s_dot)
        b.step(t, 1e-3, s, s_dot)
        log.append(a.F_cyl)
        spring.append(b.F_cyl)
    bound = chamber.A * amplitude / chamber.V0          # relative size of the ln nonlinearity
    error = peak_relative_error(log, spring, "F_cyl")
    assert error < bound
    assert error > bound / 100                          # and the nonlinearity is there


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


# -- the impedance K_cyl, C_cyl against the force law ---------------------------------------

def test_spring_damper_impedance_is_minus_k_and_minus_c():
    law = SpringDamper(k=3e5, c=200.0)
    assert law.impedance((), 0.01) == (-3e5, -200.0)
    stepper = CylinderStepper(law, s=0.002, s_dot=0.1)
    stepper.step(0.0, 1e-3, 0.002, 0.1)
    assert (stepper.K_cyl, stepper.C_cyl) == (-3e5, -200.0)


@pytest.mark.parametrize("s", [0.0, 0.04, -0.05])     # V from 0.88 V0 to 1.13 V0
def test_chamber_impedance_is_the_derivative_of_its_force_law(s):
    """K = A dp/ds = -beta_e A^2 / V(s) at a fixed state z, C = -c_v: against central
    differences of Chamber.force itself (relative truncation (A ds / V)^2 / 6)."""
    law = Chamber()
    state = (law.p_s + 3e5,)
    K, C = law.impedance(state, s)
    ds, dv, s_dot = 1e-5, 1e-3, 0.02
    K_fd = (law.force(state, s + ds, s_dot) - law.force(state, s - ds, s_dot)) / (2 * ds)
    C_fd = (law.force(state, s, s_dot + dv) - law.force(state, s, s_dot - dv)) / (2 * dv)
    assert K == pytest.approx(K_fd, rel=1e-8)
    assert C == pytest.approx(C_fd, rel=1e-9) and C == -law.c_v
    if s:
        assert abs(K / law.k_linear + 1) > 0.1     # V, not V0: the stroke matters


@pytest.mark.parametrize("lambda_s, rel", [(0.0, 1e-8), (0.1, 1e-4), (1.0, 1e-3)])
def test_chamber_impedance_matches_a_difference_through_its_state(lambda_s, rel):
    """Perturb the stroke handed to a step, step, compare the outputs: dF_cyl/ds through the
    chamber's state and extrapolation is K_cyl, up to the supply flow's dependence on s over
    the step (relative ~ lambda_s H: exact for a closed chamber); the rate's difference is
    C_cyl + H K_cyl (the stroke is extrapolated with the held rate)."""
    law = Chamber(lambda_s=lambda_s)
    H, ds, dv = 1e-3, 1e-6, 1e-4
    stepper = CylinderStepper(law, max_step=H)
    for k in range(200):        # move the stroke well away from 0, V well away from V0
        stepper.step(k * H, H, 2e-4 * k, 0.2)
    saved, t, s, s_dot = stepper.get_state(), 200 * H, 0.04, 0.2

    def F_after(s_in, v_in):
        stepper.set_state(saved)
        stepper.step(t, H, s_in, v_in)
        return stepper.F_cyl

    K_fd = (F_after(s + ds, s_dot) - F_after(s - ds, s_dot)) / (2 * ds)
    C_fd = (F_after(s, s_dot + dv) - F_after(s, s_dot - dv)) / (2 * dv)
    F_after(s, s_dot)
    assert stepper.K_cyl == pytest.approx(K_fd, rel=rel)
    assert stepper.C_cyl + H * stepper.K_cyl == pytest.approx(C_fd, rel=rel)
    assert abs(stepper.K_cyl / law.k_linear + 1) > 0.1


# -- explicit coupling against the internal k3, c3 model ------------------------------------

def test_force_only_cylinder_coupling_converges_to_the_internal_model_with_first_order():
    """With the force-only port (K = C = 0) the cylinder's force lags the stroke by about H/2
    (held rate, zero-order hold on the shearer side): a first-order coupling error, which
    halves with H."""
    params = ShearerParams()
    law = SpringDamper(params.k3, params.c3)
    steps = (1e-3, 5e-4, 2.5e-4)
    errors = [coupling_error(jacobi_run(H, 1.0, law, impedance=False), jacobi_run(H, 1.0)) for H in steps]
    orders = [math.log2(a / b) for a, b in zip(errors, errors[1:])]
    assert all(0.9 < order < 1.25 for order in orders), (errors, orders)
    assert errors[-1] < 0.05


def test_impedance_coupled_spring_cylinders_are_the_internal_model_at_every_step_size():
    params = ShearerParams()
    law = SpringDamper(params.k3, params.c3)
    for H in (2e-3, 1e-3, 5e-4):
        assert coupling_error(jacobi_run(H, 1.0, law), jacobi_run(H, 1.0)) < 1e-12


def test_impedance_coupled_chamber_error_is_first_order_in_the_supply_rate():
    """Mode 2 through the impedance port: what remains is the chamber's own motion within a
    step, which K, C at the communication point cannot carry: the supply flow moves p by
    ~lambda_s H (p_s - p) over a step (first order, proportional to lambda_s); a closed
    chamber (lambda_s = 0) leaves only the ln law's curvature, second order. Same held loads
    in all runs, reference at H / 16."""
    def error(law, H):
        reference = jacobi_run(H / 16, 1.0, law, load_period=2e-3)[::16]
        return coupling_error(jacobi_run(H, 1.0, law, load_period=2e-3), reference)

    supplied = [error(Chamber(lambda_s=1.0), H) for H in (2e-3, 1e-3)]
    closed = [error(Chamber(lambda_s=0.0), H) for H in (2e-3, 1e-3)]
    assert 0.9 < math.log2(supplied[0] / supplied[1]) < 1.2, supplied
    assert 1.8 < math.log2(closed[0] / closed[1]) < 2.3, closed
    assert closed[1] < 1e-2 * supplied[1] and supplied[1] < 5e-3


# -- F_cyl's time derivatives (fmi2GetRealOutputDerivatives of HydraulicCylinder) ---------------

def _forces(law, s, s_dot, times, max_step=1e-5):
    """F_cyl and F_cyl_rates published after stepping to each of `times` (from 0, with s, s_dot
    held as inputs), and K_cyl at the last: the cylinder's own output over time."""
    stepper = CylinderStepper(law, max_step=max_step, s=s, s_dot=s_dot)
    out, t = [], 0.0
    for target in times:
        stepper.step(t, target - t, s + t * s_dot, s_dot)
        t = target
        out.append((stepper.F_cyl, stepper.F_cyl_rates))
    return out, stepper.K_cyl


@pytest.mark.parametrize("lambda_s", [0.1, 5.0, 50.0])
def test_chamber_force_rates_at_fixed_strokes_are_the_forces_own_differences(lambda_s):
    """At a fixed stroke (s_dot = 0) F_cyl moves with the supply flow alone: its central
    differences over time equal the published orders 1 and 2 (truncation (lambda h)^2 / 6, / 12)."""
    law, h, t = Chamber(lambda_s=lambda_s), 1e-3 / lambda_s, 0.02
    (before, _), (at, (rate, rate2)), (after, _) = _forces(law, 3e-3, 0.0, (t - h, t, t + h))[0]
    assert abs(rate) > 1e-3 * lambda_s and rate2 != 0.0     # the flow moves F_cyl
    assert (after - before) / (2 * h) == pytest.approx(rate, rel=1e-6)
    assert (after - 2 * at + before) / h ** 2 == pytest.approx(rate2, rel=1e-5)
    stepper = CylinderStepper(law, max_step=1e-5, s=3e-3)
    stepper.step(0.0, t, 3e-3, 0.0)
    assert stepper.p_rates == pytest.approx((rate / law.A, rate2 / law.A), rel=1e-14)


@pytest.mark.parametrize("law", [SpringDamper(), Chamber(lambda_s=5.0), Chamber(lambda_s=0.0)])
def test_force_rate_along_a_moving_stroke_adds_the_impedance_share(law):
    """Along s = s0 + v t (the rate the cylinder is handed, held), dF_cyl/dt is the rate at
    fixed strokes plus K_cyl v: the impedance carries the stroke's share, the rate the rest."""
    v, h, t = 2e-3, 1e-5, 0.01
    (before, _), (_, (rate, _)), (after, _) = _forces(law, 1e-3, v, (t - h, t, t + h))[0]
    K = _forces(law, 1e-3, v, (t,))[1]
    assert (after - before) / (2 * h) == pytest.approx(rate + K * v, rel=1e-6)


def test_spring_damper_and_closed_chamber_rates_are_zero():
    for law in (SpringDamper(), Chamber(lambda_s=0.0)):
        stepper = CylinderStepper(law, s=2e-3, s_dot=0.1)
        stepper.step(0.0, 1e-3, 2e-3, 0.1)
        assert stepper.F_cyl_rates == stepper.p_rates == (0.0, 0.0)


def test_force_rates_are_part_of_the_cylinder_state():
    stepper = CylinderStepper(Chamber(lambda_s=5.0), s=2e-3)
    stepper.step(0.0, 1e-3, 2e-3, 0.0)
    saved, rates = stepper.get_state(), stepper.F_cyl_rates
    stepper.step(1e-3, 1e-3, 2e-3, 0.0)
    assert stepper.F_cyl_rates != rates
    stepper.set_state(saved)
    assert stepper.F_cyl_rates == rates and CylinderStepper.STATE_SCHEMA.problem(saved) is None
