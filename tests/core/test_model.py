"""Physical properties of the model: the spec's sanity figures, energy
conservation and balance, mirror symmetry, state checks, and a sympy-free runtime."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson

from shearer_core import HarmonicLoads, ShearerParams, accelerations, energies, simulate, state_problem
from shearer_core.model import COORDINATES, RATES, dissipated_power

# A non-trivial start: every coordinate displaced and moving.
X0 = (0.004, -0.003, 0.002, 0.05, -0.04, 0.1, -0.05, 0.02, 0.3, -0.2)
DRUM_VELOCITIES = ("drum1_vx", "drum1_vy", "drum2_vx", "drum2_vy")


def zero_loads(t):
    return np.zeros(np.shape(t) + (4,))


GUIDED = dict(k5=1e8, k6=1e8, c5=2e5, c6=2e5)    # the spec's "guided" traction values


def undamped(params: ShearerParams) -> ShearerParams:
    return params.replace(c1=0.0, c2=0.0, c3=0.0, c4=0.0, c5=0.0, c6=0.0)


def traction_rates(result):
    """ds5/dt, ds6/dt (N x 2, m/s), differentiated by hand from the spec's
    s5 = u + R (1 - cos theta) + (H/2) sin theta, s6 = u - R (1 - cos theta) + (H/2) sin theta."""
    p, theta = result.params, result.q[:, 2]
    u_dot, theta_dot = result.qd[:, 0], result.qd[:, 2]
    common = u_dot + p.H / 2 * np.cos(theta) * theta_dot
    return np.column_stack([common + p.R * np.sin(theta) * theta_dot,
                            common - p.R * np.sin(theta) * theta_dot])


def total_energy(result):
    T, U = result.energies
    return T + U


# --- The spec's sanity figures (model-spec.md, last section) -----------------

def test_accelerations_match_the_spec_sanity_figures_to_printed_digits():
    qdd = accelerations((0.01, 0.0, 0.001, 0.002, 0.0), np.zeros(5), (800.0,) * 4, ShearerParams())
    printed = (0.3714, -3.4383, -5.2079, -6.3188, 14.3020)
    for name, value, expected in zip(COORDINATES, qdd, printed):
        assert abs(value - expected) <= 0.5e-4, f"{name}_ddot = {value:.6f}, spec {expected}"


@pytest.mark.parametrize("du, printed", [
    (0.0, (-677.513, -10.4485, -110.867, 211.7621, 19.6579)),
    (0.1, (-690.6389, -10.7168, -112.9152, 216.0251, 19.8429)),
], ids=["at-rest", "du=0.1"])
def test_accelerations_with_the_guided_traction_match_the_spec_sanity_figures(du, printed):
    qdd = accelerations((0.01, 0.0, 0.001, 0.002, 0.0), (du, 0, 0, 0, 0), (800.0,) * 4, ShearerParams(**GUIDED))
    for name, value, expected in zip(COORDINATES, qdd, printed):
        digits = len(str(expected).split(".")[1])
        assert abs(value - expected) <= 0.5 * 10.0 ** -digits, f"{name}_ddot = {value:.6f}, spec {expected}"


def test_kinetic_energy_matches_the_spec_sanity_figure():
    T, U = energies(np.zeros(5), (0.1, 0.0, 0.0, 0.0, 0.0), ShearerParams())
    assert T == pytest.approx(16.0, rel=1e-12)
    assert U == pytest.approx(0.0, abs=1e-20)


# --- Energy ------------------------------------------------------------------

@pytest.mark.parametrize("traction", [{}, dict(k5=1e8, k6=3e7)], ids=["paper", "traction"])
def test_energy_is_conserved_without_damping_and_loads(traction):
    t_end, dt = (10.0, 1e-4) if not traction else (2.0, 2e-5)   # the traction springs are stiff
    result = simulate(undamped(ShearerParams(**traction)), zero_loads, t_end, dt, x0=X0,
                      every=round(1e-3 / dt))
    E = total_energy(result)
    drift = np.max(np.abs(E - E[0])) / E[0]
    print(f"undamped, unloaded {traction}: E(0) = {E[0]:.6g} J, max relative drift over {t_end} s = {drift:.3g}")
    # The state must actually exchange energy between T and U, or this proves little.
    T, _ = result.energies
    assert np.ptp(T) > 0.3 * E[0]
    if traction:    # ...and the traction springs must hold some of it
        spring = np.asarray(result["F_trac1"]) ** 2 / (2 * traction["k5"])   # k5 s5^2 / 2, c5 = 0
        assert np.max(spring) > 0.05 * E[0]
    assert drift < 1e-8, f"relative energy drift {drift:.3g}"


def test_energy_with_gravity_is_conserved_with_gravity_in_the_potential():
    params = undamped(ShearerParams(g=9.81))
    result = simulate(params, zero_loads, 2.0, 1e-4, x0=X0, every=10)
    E = total_energy(result)
    _, U = result.energies
    # Scale by the motion's energy, not by the absolute g M w offset of U.
    scale = np.ptp(U)
    drift = np.max(np.abs(E - E[0])) / scale
    print(f"g = 9.81: range of U = {scale:.6g} J, max drift / range = {drift:.3g}")
    assert drift < 1e-8, f"energy drift {drift:.3g} of the range of U"
    # Without the gravity term in U the same run is far from conservative.
    sag = params.g * (params.M * result.q[:, 1] + params.m1 * result["drum1_y"]
                      + params.m2 * result["drum2_y"])
    assert np.max(np.abs((E - sag) - (E[0] - sag[0]))) > 1e3 * drift * scale


@pytest.mark.parametrize("traction", [{}, GUIDED], ids=["paper", "guided-traction"])
def test_energy_change_equals_load_work_minus_dissipation(traction):
    # The paper's case from rest: all the energy comes from the loads.
    params, loads, dt = ShearerParams(**traction), HarmonicLoads(), 1e-4
    result = simulate(params, loads, 3.0, dt)
    v = np.column_stack([result[name] for name in DRUM_VELOCITIES])
    load_power = np.sum(result.loads * v, axis=1)
    loss_power = dissipated_power(np.hstack([result.s_dot, traction_rates(result)]), params)
    if traction:   # leaving out the traction dampers must break the balance 100 times over
        share = params.c5 * traction_rates(result)[:, 0] ** 2
        assert cumulative_simpson(share, x=result.t)[-1] > 1e-4 * cumulative_simpson(loss_power, x=result.t)[-1]
    work = cumulative_simpson(load_power, x=result.t, initial=0.0)
    dissipated = cumulative_simpson(loss_power, x=result.t, initial=0.0)
    E = total_energy(result)
    residual = (E - E[0]) - (work - dissipated)
    scale = max(np.max(np.abs(work)), np.max(dissipated))
    closure = np.max(np.abs(residual)) / scale
    print(f"energy balance over 3 s: load work {work[-1]:.6g} J, dissipated {dissipated[-1]:.6g} J, "
          f"max |residual| / max(|work|, dissipated) = {closure:.3g}")
    assert dissipated[-1] > 0.1 * scale and np.ptp(E) > 0.1 * scale
    assert closure < 1e-6, f"energy balance closes only to {closure:.3g}"


# --- Mirror symmetry -----------------------------------------------------------

def test_mirrored_machine_under_mirrored_loads_moves_as_the_mirror_image():
    params = ShearerParams(L1=1.4, R1=0.45, alpha2=math.radians(45), b2=0.33, k1=4.5e6, k4=2.4e6,
                           c2=1.3e4, c3=900.0, m2=240.0, k5=2e6, k6=5e5, c5=3e3, c6=1e4)
    loads = HarmonicLoads(F0=(800, 700, 900, 600), F=(500, 400, 300, 600), omega=(6, 5, 7, 4),
                          beta=(0.0, 1.2, 0.4, 2.0))

    def mirrored_loads(t):
        f = loads(t)
        return np.stack([-f[..., 2], f[..., 3], -f[..., 0], f[..., 1]], axis=-1)

    original = simulate(params, loads, 2.0, 1e-3)
    image = simulate(params.mirrored(), mirrored_loads, 2.0, 1e-3)
    expected = np.column_stack([-original.q[:, 0], original.q[:, 1], -original.q[:, 2],
                                original.q[:, 4], original.q[:, 3]])
    scale = np.max(np.abs(original.q), axis=0)
    error = np.max(np.abs(image.q - expected), axis=0) / scale
    assert np.all(error < 1e-10), dict(zip(COORDINATES, error))
    # The case is not symmetric in itself: the two rockers move differently.
    assert np.max(np.abs(original.q[:, 3] - original.q[:, 4])) > 0.1 * scale[3]


# --- State checks ----------------------------------------------------------------

def test_paper_trajectory_has_no_state_problem():
    params = ShearerParams()
    result = simulate(params, HarmonicLoads(), 30.0, 1e-3, every=20)
    problems = [(t, state_problem(q, qd, params)) for t, q, qd in zip(result.t, result.q, result.qd)]
    assert [p for p in problems if p[1] is not None] == []


@pytest.mark.parametrize("index", range(10))
def test_state_problem_names_a_non_finite_variable(index):
    x = np.array(X0)
    x[index] = math.nan
    message = state_problem(x[:5], x[5:], ShearerParams())
    assert message is not None and (COORDINATES + RATES)[index] in message and "nan" in message


def walking_unit_2_shortened_to(fraction, theta=-0.02, p=ShearerParams()):
    """q that puts A2 straight above its foot at fraction * h (unit 1 stays sound)."""
    dx = p.R * math.cos(theta) + p.H / 2 * math.sin(theta) - p.R
    dy = p.R * math.sin(theta) - p.H / 2 * math.cos(theta) + p.H / 2
    return (-dx, -dy - (1 - fraction) * p.h, theta, 0.0, 0.0)


@pytest.mark.parametrize("q, qd, params, words", [
    ((0, 0, 0.8, 0, 0), (0,) * 5, ShearerParams(), ("theta", "45")),
    ((0, 0, -0.8, 0, 0), (0,) * 5, ShearerParams(), ("theta", "45")),
    ((0, -0.95 * 0.05, 0, 0, 0), (0,) * 5, ShearerParams(), ("walking unit 1",)),
    (lambda: walking_unit_2_shortened_to(0.05), (0,) * 5, ShearerParams(), ("walking unit 2",)),
    ((0, 11 * 0.05, 0, 0, 0), (0,) * 5, ShearerParams(), ("walking unit 1",)),
    ((0, 0, 0, math.radians(31), 0), (0,) * 5, ShearerParams(), ("rocker 1", "phi1")),
    ((0, 0, 0, 0, -math.radians(121)), (0,) * 5, ShearerParams(), ("rocker 2", "phi2")),
    ((0, 0, 0, -math.asin(0.1), 0), (0,) * 5, ShearerParams(R1=1.0, b1=0.1), ("cylinder 1",)),
    ((0, 0, 0, 0, 0), (150, 0, 0, 0, 0), ShearerParams(), ("u_dot",)),
    ((0, 0, 0, 0, 0), (0, 0, 0, 0, -2e3), ShearerParams(), ("phi2_dot",)),
])
def test_state_problem_names_the_violated_bound(q, qd, params, words):
    q = q() if callable(q) else q
    message = state_problem(q, qd, params)
    assert message is not None
    for word in words:
        assert word in message, message


def test_state_problem_accepts_states_just_inside_the_bounds():
    params = ShearerParams()
    assert state_problem(walking_unit_2_shortened_to(0.15), (0,) * 5, params) is None
    assert state_problem((0, -0.85 * params.h, 0, 0, 0), (0,) * 5, params) is None
    assert state_problem((0, 0, 0, math.radians(29), -math.radians(119)), (99, 0, 0, 0, 999), params) is None
