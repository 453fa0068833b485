"""Equilibrium, linearisation and modes checked against the nonlinear model itself.

Independent references: free vibrations simulated with the nonlinear model
(RK4) and measured from their peaks; the fixed point of the simulation; the
walking units' deformations (zero along the swing mechanism); the rigid
pendulum formula for the swing mode.
"""
import math

import numpy as np
import pytest

from shearer_core import HarmonicLoads, ShearerParams, accelerations, deformations, simulate
from shearer_studies.analysis import (ZERO_FREQUENCY, default_step, find_equilibria, harmonic_response,
                                   input_matrix, linearize, modes, pendulum_frequency, state_derivative,
                                   walking_mode_vs_load)

PARAMS = ShearerParams()
PAPER_STATIC = (800.0, 800.0, 800.0, 800.0)
NO_LOAD = (0.0, 0.0, 0.0, 0.0)


def constant(f):
    return HarmonicLoads(F0=f, F=(0.0, 0.0, 0.0, 0.0))


def measured_peaks(t, y):
    """Times and heights of the local maxima of y, each refined by a parabola through three samples."""
    k = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
    a, b, c = y[k - 1], y[k], y[k + 1]
    shift = 0.5 * (a - c) / (a - 2 * b + c)
    dt = t[1] - t[0]
    return t[k] + shift * dt, b - 0.25 * (a - c) * shift


def free_vibration(f, q_eq, eigenvector, amplitude, t_end, dt=1e-3):
    """Nonlinear response from x_eq + amplitude * Re(eigenvector) (a single mode in linear theory)."""
    x0 = np.concatenate([q_eq, np.zeros(5)]) + amplitude * np.real(eigenvector)
    return simulate(PARAMS, constant(f), t_end, dt, x0=x0)


def pick(lin, predicate):
    values, vectors = np.linalg.eig(lin.A)
    for value, vector in sorted(zip(values, vectors.T), key=lambda vv: abs(vv[0])):
        if value.imag > 0 and predicate(value):
            return value, vector / np.max(np.abs(vector[:5]))
    raise AssertionError("no such mode")


@pytest.mark.parametrize("band", [(25.0, 35.0), (70.0, 85.0)], ids=["cylinder_31rad_s", "coupled_77rad_s"])
def test_eigenvalue_matches_decay_and_frequency_of_nonlinear_free_vibration(band):
    lin = linearize(PARAMS, np.zeros(5), NO_LOAD)
    value, vector = pick(lin, lambda v: band[0] < v.imag < band[1])
    result = free_vibration(NO_LOAD, np.zeros(5), vector, 1e-4, t_end=3.0)
    coordinate = int(np.argmax(np.abs(vector[:5])))
    times, heights = measured_peaks(result.t, result.q[:, coordinate] * np.sign(vector[coordinate].real))
    keep = heights > 0.02 * heights[0]
    times, heights = times[keep], heights[keep]
    assert times.size >= 10
    omega_d = 2 * math.pi / np.mean(np.diff(times))
    sigma = np.polyfit(times, np.log(heights), 1)[0]
    assert omega_d == pytest.approx(value.imag, rel=1e-4)
    assert sigma == pytest.approx(value.real, rel=1e-3)


def test_swing_mode_under_load_matches_nonlinear_free_vibration():
    f = tuple(0.25 * v for v in PAPER_STATIC)
    report = find_equilibria(PARAMS, f)
    lin = linearize(PARAMS, report.q, f)
    value, vector = pick(lin, lambda v: v.imag < 5.0)
    result = free_vibration(f, report.q, vector, 1e-4, t_end=14.0)
    y = (result.q[:, 0] - report.q[0]) * np.sign(vector[0].real)
    times, heights = measured_peaks(result.t, y)
    assert times.size >= 3
    assert 2 * math.pi / np.mean(np.diff(times)) == pytest.approx(value.imag, rel=1e-4)
    # zeta ~ 2.5e-6 (the units' dampers act along them, not across the swing): the measured
    # decay over 10 s is a few 1e-5, and must still match the eigenvalue's real part
    assert np.polyfit(times, np.log(heights), 1)[0] == pytest.approx(value.real, rel=5e-2)
    assert -value.real / abs(value) < 1e-4


def test_equilibrium_is_a_fixed_point_of_the_simulation():
    report = find_equilibria(PARAMS, PAPER_STATIC)
    q = report.q
    assert report.stable[0]
    assert np.max(np.abs(accelerations(q, np.zeros(5), PAPER_STATIC, PARAMS))) < 1e-9
    result = simulate(PARAMS, constant(PAPER_STATIC), 1.0, 1e-3, x0=np.concatenate([q, np.zeros(5)]))
    assert np.max(np.abs(result.q - q)) < 1e-9
    # the walking units must tilt to carry the horizontal load (they have no stiffness across)
    assert q[0] > 0.5 * PARAMS.h * math.sin(math.radians(45.0))


def test_equilibrium_without_load_is_reported_not_unique():
    report = find_equilibria(PARAMS, NO_LOAD)
    assert not report.unique
    assert "not unique" in report.message
    assert len(report.solutions) >= 3
    assert not any(report.isolated)
    for q in report.solutions:
        assert np.max(np.abs(accelerations(q, np.zeros(5), NO_LOAD, PARAMS))) < 1e-9
        # all lie on the swing mechanism: both walking units keep their free length
        assert np.max(np.abs(deformations(q, PARAMS)[:2])) < 1e-12
    assert np.ptp([q[0] for q in report.solutions]) > PARAMS.h


def test_vertical_load_alone_holds_the_machine_at_u_zero_with_pendulum_stiffness():
    f = (0.0, 800.0, 0.0, 800.0)
    report = find_equilibria(PARAMS, f)
    q = report.q
    assert report.stable[0] and report.isolated[0]
    assert abs(q[0]) < 1e-4
    assert np.max(np.abs(accelerations(q, np.zeros(5), f, PARAMS))) < 1e-9
    slowest = modes(linearize(PARAMS, q, f), PARAMS)[0]
    assert slowest.dominant == "u"
    assert slowest.omega_n == pytest.approx(math.sqrt(1600.0 / ((PARAMS.M + 400.0) * PARAMS.h)), rel=5e-3)


def test_zero_stiffness_walking_mode_at_rest():
    found = modes(linearize(PARAMS, np.zeros(5), NO_LOAD), PARAMS)
    zero = [m for m in found if m.kind == "zero"]
    assert len(zero) == 1
    assert zero[0].omega_n < ZERO_FREQUENCY
    assert zero[0].dominant == "u"
    assert all(m.kind == "oscillatory" and m.zeta > 0 for m in found if m.kind != "zero")


def test_swing_mode_stiffens_like_a_pendulum_under_load():
    rows = walking_mode_vs_load(PARAMS, PAPER_STATIC, [0.0, 0.05, 0.25, 1.0])
    kinds = [mode.kind for _, _, mode in rows]
    omegas = [mode.omega_n for _, _, mode in rows]
    assert kinds == ["zero", "oscillatory", "oscillatory", "oscillatory"]
    assert np.all(np.diff(omegas) > 0)
    estimate = pendulum_frequency(PARAMS, [0.05 * v for v in PAPER_STATIC])
    assert omegas[1] == pytest.approx(estimate, rel=1e-3)   # exact as the load -> 0
    # at full load the rockers' flexibility lowers it, by about (omega / omega_rocker)^2 / 2 ~ 1 %
    assert omegas[3] == pytest.approx(pendulum_frequency(PARAMS, PAPER_STATIC), rel=2e-2)


def test_jacobian_does_not_depend_on_the_difference_step():
    q = find_equilibria(PARAMS, PAPER_STATIC).q
    fine = linearize(PARAMS, q, PAPER_STATIC, step=default_step(np.concatenate([q, np.zeros(5)]), PARAMS))
    coarse = linearize(PARAMS, q, PAPER_STATIC, step=10 * fine.step)
    assert np.max(np.abs(fine.A - coarse.A)) < 1e-7 * np.max(np.abs(fine.A))
    assert fine.error < 1e-8


@pytest.mark.parametrize("preset, load", [("paper", PAPER_STATIC), ("paper", NO_LOAD), ("guided", PAPER_STATIC)])
def test_the_exact_jacobian_equals_the_central_differences_to_their_accuracy(preset, load):
    """linearize's default, the generated derivatives, against its difference quotients at an
    equilibrium, to their accuracy: their truncation estimate `error` (~1e-11 of max |A|) plus
    their round-off, eps |f| / h ~ eps^(2/3) of max |A| at the step eps^(1/3) s (docs/analysis.md)."""
    params = ShearerParams.preset(preset)
    q = find_equilibria(params, load).q
    exact = linearize(params, q, load)
    differences = linearize(params, q, load, step=default_step(exact.x_eq, params))
    assert exact.step is None and exact.error == 0.0
    accuracy = differences.error + np.finfo(float).eps ** (2.0 / 3.0)
    assert np.max(np.abs(exact.A - differences.A)) <= accuracy * np.max(np.abs(exact.A))
    x = exact.x_eq
    B = np.empty((10, 4))
    for k in range(4):   # x' is affine in the loads: differences of 1 N are exact to round-off
        df = np.eye(4)[k]
        B[:, k] = (state_derivative(x, np.add(load, df), params) - state_derivative(x, np.subtract(load, df),
                                                                                     params)) / 2.0
    assert np.max(np.abs(input_matrix(params, q, load) - B)) < 1e-9 * np.max(np.abs(B))


def test_no_equilibrium_is_reported_when_the_loads_tear_the_machine_apart():
    report = find_equilibria(PARAMS, (2e7, 2e7, 2e7, 2e7))
    assert not report.found
    assert "no static equilibrium" in report.message
    with pytest.raises(ValueError):
        report.q


def test_linear_forced_response_matches_a_weakly_forced_nonlinear_run():
    """Started on the predicted periodic state, the nonlinear run stays on it (to its nonlinearity)."""
    mean, scale = PAPER_STATIC, 1e-3   # 0.5 N harmonic loads: nonlinear terms ~ 1e-3 of the response
    loads = HarmonicLoads(F0=mean, F=(500.0 * scale,) * 4)
    q = find_equilibria(PARAMS, mean).q
    lin = linearize(PARAMS, q, mean)
    X = harmonic_response(lin, input_matrix(PARAMS, q, mean), loads.F, loads.beta, 6.0)
    x0 = np.concatenate([q, np.zeros(5)]) + X.imag
    result = simulate(PARAMS, loads, 3.0, 1e-3, x0=x0)
    predicted = q + np.imag(np.outer(np.exp(6j * result.t), X[:5]))
    error = np.max(np.abs(result.q - predicted), axis=0) / np.abs(X[:5])
    assert np.all(error < 1e-2)


def test_modes_command_reports_the_mechanism_and_writes_its_figures(tmp_path, capsys, monkeypatch):
    from figure_tools import capture_figures, data_axes, figure_for, inked_panels
    from shearer_cli.cli import main

    saved = capture_figures(monkeypatch)
    assert main(["modes", "--scales", "0,1", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "singular static Jacobian" in text and "| zero |" in text
    assert (tmp_path / "modes.md").read_text().count("| oscillatory |") >= 4
    for name in ("modes.png", "modes_unloaded.png"):   # one panel of bars per mode: five modes
        axes = data_axes(figure_for(saved, name))
        assert len(axes) == 5 and all(len(ax.patches) == 5 for ax in axes), name
        assert min(inked_panels(str(tmp_path / name), figure_for(saved, name))) > 0.005, name
    walking = figure_for(saved, "walking_mode.png").axes[0].get_lines()
    assert [list(line.get_xdata()) for line in walking] == [[0.0, 1.0]] * 2   # the two load scales
    assert main(["modes", "--param", "nonsense=1"]) == 2
