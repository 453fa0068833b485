"""RK4 as implemented: its order of accuracy, agreement with an independent
high-order integrator, and simulate()'s argument checks."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from shearer_core import HarmonicLoads, ShearerParams, accelerations, simulate

X0 = (0.004, -0.003, 0.002, 0.05, -0.04, 0.1, -0.05, 0.02, 0.3, -0.2)


def states(result):
    return np.hstack([result.q, result.qd])


@pytest.mark.parametrize("x0, dts", [
    (None, (4e-3, 2e-3, 1e-3, 5e-4)),          # the paper's case, from rest
    (X0, (1e-3, 5e-4, 2.5e-4, 1.25e-4)),       # larger motion: asymptotic at smaller dt
], ids=["from-rest", "moving-start"])
def test_rk4_converges_with_order_four(x0, dts):
    """Richardson: e(dt) = max |x_dt - x_dt/2| on common output times shrinks as dt^4."""
    params, loads = ShearerParams(), HarmonicLoads()
    runs = [states(simulate(params, loads, 1.0, dt, x0=x0, every=2 ** i))
            for i, dt in enumerate(dts)]   # every run outputs at the coarsest dt's times
    scale = np.max(np.abs(runs[-1]), axis=0)
    differences = [np.max(np.abs(a - b) / scale) for a, b in zip(runs, runs[1:])]
    orders = [math.log2(a / b) for a, b in zip(differences, differences[1:])]
    print(f"RK4 dt = {dts}: differences {[f'{d:.3g}' for d in differences]}, measured orders "
          f"{[f'{p:.4f}' for p in orders]}")
    for p in orders:
        assert abs(p - 4.0) < 0.2, f"measured order {p:.4f} (all: {orders})"


def dop853_reference(params, loads, t_eval, x0):
    def rhs(t, x):
        return np.concatenate([x[5:], accelerations(x[:5], x[5:], loads(t), params)])
    solution = solve_ivp(rhs, (t_eval[0], t_eval[-1]), x0, method="DOP853", t_eval=t_eval,
                         rtol=1e-12, atol=1e-14)
    assert solution.success, solution.message
    return solution.y.T


def test_rk4_agrees_with_dop853_on_the_paper_case():
    params, loads = ShearerParams(), HarmonicLoads()
    result = simulate(params, loads, 1.0, 1e-4, every=10)
    reference = dop853_reference(params, loads, result.t, np.zeros(10))
    scale = np.max(np.abs(reference), axis=0)
    error = np.max(np.abs(states(result) - reference), axis=0) / scale
    print("RK4 (dt = 1e-4 s) vs DOP853 over 1 s, max |difference| / max |x| per coordinate: "
          + ", ".join(f"{e:.2g}" for e in error))
    assert np.all(error < 1e-8), error


@pytest.mark.parametrize("t_end, dt", [
    (1.0, 0.0), (1.0, -1e-3), (1.0, math.nan), (1.0, math.inf), (math.nan, 1e-3),
    (0.0, 1e-3), (-1.0, 1e-3), (1.0, 3e-3), (1e-4, 1e-3), ("1", 1e-3), (1.0, None),
])
def test_simulate_rejects_bad_time_grids(t_end, dt):
    with pytest.raises(ValueError, match="t_end|dt"):
        simulate(ShearerParams(), HarmonicLoads(), t_end, dt)


@pytest.mark.parametrize("x0, word", [
    (np.zeros(9), "10 values"), (np.zeros(11), "10 values"),
    ((0, 0, math.nan, 0, 0, 0, 0, 0, 0, 0), "theta"),
    ((0, 0, 0, 0, 0, 0, 0, 0, 0, math.inf), "phi2_dot"),
])
def test_simulate_rejects_bad_initial_states(x0, word):
    with pytest.raises(ValueError, match=word):
        simulate(ShearerParams(), HarmonicLoads(), 0.01, 1e-3, x0=x0)


def test_simulate_rejects_loads_that_are_not_finite():
    with pytest.raises(ValueError, match="f2"):
        simulate(ShearerParams(), lambda t: np.array([0.0, math.nan, 0.0, 0.0]), 0.01, 1e-3)


def test_simulate_output_grid_is_the_requested_one():
    result = simulate(ShearerParams(), HarmonicLoads(), 0.1, 1e-3, every=10)
    assert np.allclose(result.t, np.arange(11) * 0.01, rtol=0, atol=1e-15)
    assert np.allclose(result.loads, HarmonicLoads()(result.t), rtol=0, atol=1e-9)
