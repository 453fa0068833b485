"""The exact partial derivatives (shearer_core.jacobian over the generated _jacobian.py) against
central finite differences of the kernel's own functions, at random admissible states of the
paper and guided presets, with the internal cylinders and with the external hydraulics (the
impedance about the state itself, and held about other strokes as inside a step).

The references below call only _kernel and dostep, never the Jacobian code: x' is
(qd, accelerations_into) with the port doStep would build, the outputs are dostep.outputs
(and, for held reference strokes, minus port_forces_into as do_step writes F_hyd).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from shearer_core import ShearerParams, _kernel, dostep, jacobian
from shearer_core.interface import OUTPUTS
from shearer_core.model import state_problem

N_CASES = 6
TOLERANCE = 1e-6
FIFTH_ROOT_EPS = np.finfo(float).eps ** (1.0 / 5.0)
# Input scales for the steps (N, N, N/m, N.s/m): x' and the outputs are affine in every input,
# so a central difference has no truncation error there and a large step only cuts round-off.
INPUT_SCALES = (1e3,) * 4 + (1e4, 1e4, 1e6, 1e4, 1e6, 1e4) + (1e4, 1e4)   # ..., tau_arm1, tau_arm2 (N m)
MODES = {"internal": (False, False), "port about x": (True, False), "port held": (True, True)}


def state_scales(params):
    """Lengths on which the model bends: h for u, w (the walking units' sqrt), the angle that moves the
    body's end by h for the angles, 100 1/s times those for the rates (above the highest mode, ~80 rad/s)."""
    angle = params.h / (params.L / 2)
    scale = np.array([params.h, params.h, angle, angle, angle])
    return np.concatenate([scale, 100.0 * scale])


def steps(x, inputs, params):
    """Step per column for the fourth-order central difference: eps^(1/5) max(|value|, scale),
    where its truncation (~h^4 |f^(5)| / 30, with |f^(5)| ~ |f'| / scale^4) and round-off
    (~eps |f| / h) balance. The second-order difference at its own best step, eps^(1/3) scale,
    is round-off bound above 1e-6 where a large output varies little along a column
    (E_kin along phi2: 0.03 J/rad of some 1e3 J)."""
    return (FIFTH_ROOT_EPS * np.maximum(np.abs(x), state_scales(params)),
            FIFTH_ROOT_EPS * np.maximum(np.abs(inputs), INPUT_SCALES))


def strokes(x, p):
    out = [0.0] * 4
    _kernel.port_strokes_into(list(x), p, out)
    return out


def reference_derivative(x, inputs, p, external, ref):
    """x' as doStep's RK4 evaluates it: the port's impedance about ref, or about x itself."""
    q = [0.0] * dostep.N_PARAMS
    dostep._effective_params(p, external, q)
    port = [0.0] * 10 + list(inputs[10:12])   # the hydraulic port, then the arm torques (always)
    if external:
        port[0:6] = list(inputs[4:10])
        port[6:10] = strokes(x, q) if ref is None else list(ref)
    acc = [0.0] * 5
    _kernel.accelerations_into(list(x), list(inputs[:4]), port, q, acc)
    return np.array(list(x[5:]) + acc)


def reference_outputs(x, inputs, p, external, ref):
    """dostep.outputs (F_hyd = -F_cyl about x), or with ref F_hyd as do_step writes it at a step's end."""
    work = [[0.0] * dostep.WORK_COLS for _ in range(dostep.WORK_ROWS)]
    out = [0.0] * dostep.N_OUTPUTS
    dostep.outputs(list(x), list(inputs), p, external, out, work)
    if external and ref is not None:
        q = [0.0] * dostep.N_PARAMS
        dostep._effective_params(p, external, q)
        forces = [0.0] * 2
        _kernel.port_forces_into(list(x), list(inputs[4:10]) + list(ref) + list(inputs[10:12]), q,
                                 forces)
        out[dostep._F_HYD], out[dostep._F_HYD + 1] = -forces[0], -forces[1]
    return np.array(out)


def random_case(rng, params, external, held):
    """An admissible state, inputs (loads; the port's force, stiffness and damping as a hydraulic
    cylinder gives them: K, C <= 0; the arm torques) and reference strokes near the state's."""
    while True:
        h, R = params.h, params.R
        q = np.array([rng.uniform(-0.3, 0.3) * h, rng.uniform(-0.2, 0.2) * h,
                      rng.uniform(-0.2, 0.2) * h / R, rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)])
        qd = rng.uniform(-1.0, 1.0, 5)
        if state_problem(q, qd, params) is None:
            break
    inputs = np.concatenate([rng.uniform(-3000.0, 3000.0, 4), rng.uniform(-5e4, 5e4, 2),
                             [-rng.uniform(1e5, 5e6), -rng.uniform(1e3, 5e4),
                              -rng.uniform(1e5, 5e6), -rng.uniform(1e3, 5e4)],
                             rng.uniform(-1e5, 1e5, 2)])   # tau_arm1, tau_arm2 (N m)
    x = np.concatenate([q, qd])
    p = params.as_tuple()
    ref = None
    if held:
        q_eff = [0.0] * dostep.N_PARAMS
        dostep._effective_params(p, external, q_eff)
        ref = np.array(strokes(x, q_eff)) + rng.uniform(-1e-3, 1e-3, 4) * np.array([1.0, 10.0, 1.0, 10.0])
    return x, inputs, ref


def cases(seed):
    rng = np.random.default_rng(seed)
    for preset in ("paper", "guided"):
        params = ShearerParams.preset(preset)
        for mode, (external, held) in MODES.items():
            for _ in range(N_CASES):
                yield (f"{preset}, {mode}", params, external, *random_case(rng, params, external, held))


def central_differences(function, point, step, *, other):
    """Columns d function / d point_j by the fourth-order central difference of step_j,
    (8 (f(+h) - f(-h)) - (f(+2h) - f(-2h))) / 12 h."""
    columns = []
    for j, h in enumerate(step):
        e = np.zeros(point.size)
        e[j] = h
        near = function(point + e, *other) - function(point - e, *other)
        far = function(point + 2 * e, *other) - function(point - 2 * e, *other)
        columns.append((8.0 * near - far) / (12.0 * h))
    return np.array(columns).T


def row_groups(units):
    """Row indices by unit: a column's error is relative to the rows in its own unit, so a small
    output (a deformation in m) is not judged against a large one (an energy in J)."""
    groups = {}
    for i, unit in enumerate(units):
        groups.setdefault(unit, []).append(i)
    return list(groups.values())


STATE_UNITS = [v.unit for v in OUTPUTS[:10]]
DERIVATIVE_UNITS = [f"{unit}/s" for unit in STATE_UNITS]
OUTPUT_UNITS = [v.unit for v in OUTPUTS]


def column_errors(exact, estimate, groups):
    """Worst relative difference per column and row group; where the exact column is 0 in a group,
    the difference quotient must be 0 too (the function does not depend on that value)."""
    worst = np.zeros(exact.shape[1])
    for rows in groups:
        for j in range(exact.shape[1]):
            size = np.max(np.abs(exact[rows, j]))
            error = np.max(np.abs(estimate[rows, j] - exact[rows, j]))
            worst[j] = max(worst[j], error / size if size else (math.inf if error else 0.0))
    return worst


def test_the_state_derivatives_and_outputs_equal_central_differences():
    worst = {}
    for name, params, external, x, inputs, ref in cases(seed=1):
        p = params.as_tuple()
        dx, A, B, C, D = jacobian.jacobians(x, inputs, params, external, ref)
        hx, hu = steps(x, inputs, params)
        args = (p, external, ref)
        checks = {
            "dx'/dx": (A, central_differences(lambda x_, u, *a: reference_derivative(x_, u, *a), x, hx,
                                              other=(inputs, *args)), DERIVATIVE_UNITS),
            "dx'/du": (B, central_differences(lambda u, x_, *a: reference_derivative(x_, u, *a), inputs, hu,
                                              other=(x, *args)), DERIVATIVE_UNITS),
            "dy/dx": (C, central_differences(lambda x_, u, *a: reference_outputs(x_, u, *a), x, hx,
                                             other=(inputs, *args)), OUTPUT_UNITS),
            "dy/du": (D, central_differences(lambda u, x_, *a: reference_outputs(x_, u, *a), inputs, hu,
                                             other=(x, *args)), OUTPUT_UNITS),
        }
        for what, (exact, estimate, units) in checks.items():
            errors = column_errors(exact, estimate, row_groups(units))
            worst[what] = max(worst.get(what, 0.0), float(np.max(errors)))
            assert np.all(errors < TOLERANCE), (name, what, errors, x, inputs, ref)
    print("worst relative column error vs central differences:", worst)


def test_the_derivatives_carry_the_port_where_it_acts_and_nothing_where_it_does_not():
    """The structure the FMI layer will declare: loads always act; F_cyl only with external
    hydraulics; K_cyl, C_cyl only about held strokes; the arm torques always; no output depends
    on an input but F_hyd."""
    for name, params, external, x, inputs, ref in cases(seed=2):
        dx, A, B, C, D = jacobian.jacobians(x, inputs, params, external, ref)
        assert np.all(A[:5] == np.eye(10)[5:]), name                    # d(qd)/dx
        assert np.all(B[:5] == 0.0) and np.all(B[5:, :4] != 0.0), name
        assert np.all((B[5:, 4:6] != 0.0) == external), name
        assert np.all((B[5:, 6:dostep.ARM] != 0.0) == (ref is not None)), name
        assert np.all(B[5:, dostep.ARM:] != 0.0), name
        assert np.all(C[:10] == np.eye(10)), name
        f_hyd = [dostep._F_HYD, dostep._F_HYD + 1]
        others = [i for i in range(dostep.N_OUTPUTS) if i not in f_hyd]
        assert np.all(D[others] == 0.0), name
        if external and ref is None:   # F_hyd = -F_cyl
            assert np.all(D[f_hyd] == -np.eye(dostep.N_INPUTS)[4:6]) and np.all(C[f_hyd] == 0.0), name


def test_the_state_derivative_is_the_kernels_to_the_bit():
    for name, params, external, x, inputs, ref in cases(seed=3):
        dx = jacobian.jacobians(x, inputs, params, external, ref)[0]
        assert dx.tolist() == reference_derivative(x, inputs, params.as_tuple(), external, ref).tolist(), name


def test_the_loads_alone_may_be_given_and_a_wrong_count_is_refused():
    params = ShearerParams()
    x = np.zeros(10)
    full = jacobian.jacobians(x, [800.0] * 4 + [0.0] * 8, params)
    for a, b in zip(jacobian.jacobians(x, [800.0] * 4, params), full):
        assert np.array_equal(a, b)
    with pytest.raises(ValueError, match="4 loads or all 12"):
        jacobian.jacobians(x, [800.0] * 5, params)
