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


# -- where the cylinders' numbers refer to (hydraulics.PortReference), the Jacobi coupling ----------

def _jacobi_spring_cylinders(params, steps, referred=True, impedance=True):
    """HeldInputStepper with external hydraulics and two mode-1 CylinderSteppers coupled the
    Jacobi way (each steps from t_k with the other's outputs at t_k), the port referred to
    where the cylinders evaluated (PortReference) or, referred=False, taken as if at the
    shearer's own start. Returns the outputs after each step."""
    from shearer_core.hydraulics import CylinderStepper, SpringDamper
    from shearer_core.hydraulics import PortReference, strokes_of

    shearer = HeldInputStepper(params, X0, 1e-3, external_hydraulics=True, backend="python")
    cylinders = [CylinderStepper(SpringDamper(k, c), s=s, s_dot=v) for k, c, s, v in
                 zip((params.k3, params.k4), (params.c3, params.c4), *[strokes_of(shearer.outputs)[i::2]
                                                                       for i in (0, 1)])]
    port, t, rows = PortReference(strokes_of(shearer.outputs)), 0.0, []
    for k, H in enumerate(steps):
        strokes = strokes_of(shearer.outputs)
        F = [c.F_cyl for c in cylinders]
        K, C = ([c.K_cyl for c in cylinders], [c.C_cyl for c in cylinders]) if impedance else ([0.0] * 2,) * 2
        if referred:
            port.step(shearer, t, H, held_loads(k), F, K, C)
        else:
            shearer.step(t, H, held_loads(k), F, K, C)
        for i, cylinder in enumerate(cylinders):
            cylinder.step(t, H, strokes[2 * i], strokes[2 * i + 1])
        t += H
        rows.append(list(shearer.outputs))
    return np.array(rows)


def _internal(params, steps):
    stepper, t, rows = HeldInputStepper(params, X0, 1e-3, backend="python"), 0.0, []
    for k, H in enumerate(steps):
        stepper.step(t, H, held_loads(k))
        t += H
        rows.append(list(stepper.outputs))
    return np.array(rows)


def test_jacobi_coupled_spring_cylinders_equal_the_internal_ones_when_the_port_is_referred():
    """In a Jacobi master a cylinder's F_cyl at t_k is for the stroke it extrapolated,
    s_{k-1} + H s_dot_{k-1}, not for the shearer's s_k. Applied about that point the mode-1
    law is exact (round-off, variable steps included, so each step's own H is used); taken
    as if at s_k it is not (the rate's O(H) mismatch times c), which is why PortReference exists."""
    params = ShearerParams()
    steps = [1e-3, 5e-4, 1e-3, 2e-3, 7e-4] * 160
    internal = _internal(params, steps)
    amplitude = np.max(np.abs(internal[:, :5]), axis=0)
    error = lambda rows: np.max(np.abs(rows[:, :5] - internal[:, :5]), axis=0) / amplitude
    referred = error(_jacobi_spring_cylinders(params, steps))
    at_start = error(_jacobi_spring_cylinders(params, steps, referred=False))
    print(f"referred: {np.max(referred):.2g}, taken at the shearer's start: {np.max(at_start):.2g}")
    assert np.all(referred < 1e-9), referred
    assert np.max(at_start) > 1e-3


def _held_spring_forces_by_hand(params, steps):
    """The force-only Jacobi coupling of two mode-1 cylinders written out here, with neither
    CylinderStepper nor PortReference: over step k the shearer holds F_i = -(k_i s_end + c_i s_dot),
    the cylinder's force where it extrapolated the previous step's strokes to, s_end = s + H s_dot
    (at t_0: the initial strokes). Returns the outputs after each step."""
    shearer = HeldInputStepper(params, X0, 1e-3, external_hydraulics=True, backend="python")
    laws = ((params.k3, params.c3), (params.k4, params.c4))
    out = shearer.outputs
    F = [-(k * out[s] + c * out[v]) for (k, c), s, v in zip(laws, (S3, S4), (S3_DOT, S4_DOT))]
    t, rows = 0.0, []
    for k, H in enumerate(steps):
        out = list(shearer.outputs)
        shearer.step(t, H, held_loads(k), F, (0.0, 0.0), (0.0, 0.0))
        F = [-(k_ * (out[s] + H * out[v]) + c * out[v]) for (k_, c), s, v in zip(laws, (S3, S4), (S3_DOT, S4_DOT))]
        t += H
        rows.append(list(shearer.outputs))
    return np.array(rows)


def test_force_only_through_the_port_reference_is_the_held_force_bit_for_bit():
    """K = C = 0: the port reference moves nothing, the cylinders' outputs are held as they
    are. Compared with the coupling written out by hand (not with another run through the
    same PortReference and CylinderStepper, which would be equal by construction)."""
    params = ShearerParams()
    steps = [1e-3, 5e-4, 1e-3, 2e-3, 7e-4] * 40
    through_port = _jacobi_spring_cylinders(params, steps, impedance=False)
    by_hand = _held_spring_forces_by_hand(params, steps)
    assert np.array_equal(through_port, by_hand)
    assert np.array_equal(through_port[:, [F_HYD1, F_HYD2]], by_hand[:, [F_HYD1, F_HYD2]])
    # the hold is visible: the impedance port's run is another one (else the equality shows little)
    impedance = _jacobi_spring_cylinders(params, steps)
    assert np.max(np.abs(impedance[:, :5] - through_port[:, :5])) > 1e-6 * np.max(np.abs(through_port[:, :5]))


@pytest.mark.parametrize("name, position", [("K_cyl1", 2), ("C_cyl2", 5), ("F_cyl2", 1)])
@pytest.mark.parametrize("bad, word", [(math.nan, "not finite"), (2e12, "beyond any physical value")])
def test_bad_port_inputs_reach_the_stepper_by_name_through_the_port_reference(name, position, bad, word):
    from shearer_core.hydraulics import PortReference, strokes_of

    stepper = HeldInputStepper(ShearerParams(), X0, 1e-3, external_hydraulics=True, backend="python")
    port = PortReference([1.0, 2.0, 3.0, 4.0])   # far from the strokes: a shift would be large
    values = [10.0, 20.0, -1e5, -1e3, -1e5, -1e3]
    values[position] = bad
    with pytest.raises(StepError, match=rf"\b{name}\b.*{word}"):
        port.step(stepper, 0.0, 1e-3, (0.0,) * 4, values[0:2], (values[2], values[4]), (values[3], values[5]))
    assert port.reference == [1.0, 2.0, 3.0, 4.0] and stepper.time == 0.0
    # with good values the reference moves on to the extrapolated strokes at the start
    values[position] = 0.0 if position != 1 else 5.0
    start = strokes_of(stepper.outputs)
    port.step(stepper, 0.0, 1e-3, (0.0,) * 4, values[0:2], (values[2], values[4]), (values[3], values[5]))
    assert port.reference == [start[0] + 1e-3 * start[1], start[1], start[2] + 1e-3 * start[3], start[3]]
