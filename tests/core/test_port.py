"""The impedance port of the hydraulic cylinders (issue 14): over a communication step
from strokes s_k, rates s_dot_k the shearer applies F_cyl + K_cyl (s - s_k) + C_cyl (s_dot - s_dot_k)
at every RK4 stage. Checked against the internal cylinders, which it must reproduce exactly
(to round-off) for a linear cylinder law, and for its input checks."""
from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

from shearer_core import ShearerParams
from shearer_core.model import COORDINATES
from shearer_core.stepper import OUTPUT_NAMES, HeldInputStepper, StepError

S3, S4 = OUTPUT_NAMES.index("s3"), OUTPUT_NAMES.index("s4")
S3_DOT, S4_DOT = OUTPUT_NAMES.index("s3_dot"), OUTPUT_NAMES.index("s4_dot")
F_HYD1, F_HYD2 = OUTPUT_NAMES.index("F_hyd1"), OUTPUT_NAMES.index("F_hyd2")
X0 = (0.004, -0.003, 0.002, 0.05, -0.04, 0.1, -0.05, 0.02, 0.3, -0.2)
backends = ["python"] + (["numba"] if importlib.util.find_spec("numba") else [])


def held_loads(k):
    """The paper's loads sampled at t_k and held over step k."""
    t = k * 1e-3
    return (800 + 500 * math.sin(6 * t), 800 + 500 * math.sin(6 * t + math.pi / 2),
            800 + 500 * math.sin(6 * t), 800 + 500 * math.sin(6 * t + math.pi / 2))


def spring_cylinder_port(stepper, params, impedance=True):
    """What a mode-1 cylinder (F_cyl = -(k s + c s_dot), the paper's k3, c3, k4, c4) hands over
    at the start of a step: its force at (s_k, s_dot_k) and, with impedance, K = -k, C = -c."""
    out = stepper.outputs
    F = (-(params.k3 * out[S3] + params.c3 * out[S3_DOT]), -(params.k4 * out[S4] + params.c4 * out[S4_DOT]))
    if not impedance:
        return F, (0.0, 0.0), (0.0, 0.0)
    return F, (-params.k3, -params.k4), (-params.c3, -params.c4)


def run_pair(params, backend, impedance, steps=1000, H=1e-3):
    internal = HeldInputStepper(params, X0, 1e-3, backend=backend)
    external = HeldInputStepper(params, X0, 1e-3, external_hydraulics=True, backend=backend)
    rows_in, rows_ex = [], []
    for k in range(steps):
        internal.step(k * H, H, held_loads(k))
        external.step(k * H, H, held_loads(k), *spring_cylinder_port(external, params, impedance))
        rows_in.append(list(internal.outputs))
        rows_ex.append(list(external.outputs))
    return np.array(rows_in), np.array(rows_ex)


@pytest.mark.parametrize("backend", backends)
@pytest.mark.parametrize("params", [ShearerParams(), ShearerParams(k5=1e8, k6=1e8, c5=2e5, c6=2e5)],
                         ids=["paper", "guided"])
def test_spring_cylinders_through_the_impedance_port_equal_the_internal_cylinders(params, backend):
    """The cylinder law is linear in s, s_dot, so the port's force equals -(k s + c s_dot) at every
    stage: 1 s of 1 ms steps must agree to round-off (1e-9 of each coordinate's amplitude),
    F_hyd (the port's force at the end of each step) included."""
    internal, external = run_pair(params, backend, impedance=True)
    amplitude = np.max(np.abs(internal[:, :5]), axis=0)
    error = np.max(np.abs(external[:, :5] - internal[:, :5]), axis=0) / amplitude
    print(f"{backend}: impedance port vs internal cylinders over 1 s, max |difference| / amplitude: "
          + ", ".join(f"{n} {e:.2g}" for n, e in zip(COORDINATES, error)))
    assert np.all(error < 1e-9), error
    for column in (F_HYD1, F_HYD2):
        scale = np.max(np.abs(internal[:, column]))
        assert np.max(np.abs(external[:, column] - internal[:, column])) < 1e-9 * scale
    # The force-only port (K = C = 0) lags by a step: it must be visibly worse, or the check is weak.
    _, held = run_pair(params, backend, impedance=False)
    held_error = np.max(np.abs(held[:, :5] - internal[:, :5]), axis=0) / amplitude
    print(f"  force-only port: " + ", ".join(f"{n} {e:.2g}" for n, e in zip(COORDINATES, held_error)))
    assert np.max(held_error) > 1e3 * np.max(error)


def test_F_hyd_reports_the_port_force_at_the_end_of_the_step():
    params = ShearerParams()
    stepper = HeldInputStepper(params, X0, 1e-3, external_hydraulics=True, backend="python")
    stepper.step(0.0, 1e-3, held_loads(0), (100.0, -200.0), (-3e5, 0.0), (0.0, -800.0))
    s0 = HeldInputStepper(params, X0, 1e-3, backend="python").outputs
    out = stepper.outputs
    expected = (100.0 - 3e5 * (out[S3] - s0[S3]), -200.0 - 800.0 * (out[S4_DOT] - s0[S4_DOT]))
    assert out[F_HYD1] == pytest.approx(-expected[0], rel=1e-12)
    assert out[F_HYD2] == pytest.approx(-expected[1], rel=1e-12)
    assert abs(out[F_HYD1] + 100.0) > 1.0 and abs(out[F_HYD2] - 200.0) > 1.0   # the impedance acted


@pytest.mark.parametrize("name, position", [("F_cyl1", 0), ("F_cyl2", 1), ("K_cyl1", 2), ("C_cyl1", 3),
                                            ("K_cyl2", 4), ("C_cyl2", 5)])
@pytest.mark.parametrize("value, word", [(math.nan, "not finite"), (math.inf, "not finite"),
                                         (-2e12, "beyond any physical value")])
def test_port_inputs_are_checked_by_name(name, position, value, word):
    stepper = HeldInputStepper(ShearerParams(), X0, 1e-3, external_hydraulics=True, backend="python")
    port = [0.0] * 6
    port[position] = value
    before = stepper.x
    with pytest.raises(StepError, match=rf"\b{name}\b.*{word}|{word}.*\b{name}\b") as refused:
        stepper.step(0.0, 1e-3, (0.0,) * 4, port[0:2], (port[2], port[4]), (port[3], port[5]))
    assert stepper.x == before and stepper.time == 0.0
    if name.startswith("K") and "beyond" in word:
        assert "N/m" in str(refused.value)


def test_port_inputs_are_ignored_with_the_internal_hydraulics():
    stepper = HeldInputStepper(ShearerParams(), X0, 1e-3, backend="python")
    reference = HeldInputStepper(ShearerParams(), X0, 1e-3, backend="python")
    stepper.step(0.0, 1e-3, (800.0,) * 4, (5e4, 5e4), (math.nan, 1e6), (1e3, 1e3))
    reference.step(0.0, 1e-3, (800.0,) * 4)
    assert stepper.outputs == reference.outputs
