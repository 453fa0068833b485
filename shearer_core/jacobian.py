"""Exact partial derivatives of the state derivatives and of the outputs (issue 18 item 3).

The generated `_jacobian.py` (shearer_codegen.codegen_jacobian: sympy derivatives of the
derivation, cse'd, solved with the kernel's own LDL^T factors; no finite differences) gives the
kernel-level derivatives; this module arranges them in the doStep's terms, x (the 10 states),
INPUTS (f1..f4, F_cyl1, F_cyl2, K_cyl1, C_cyl1, K_cyl2, C_cyl2, tau_arm1, tau_arm2) and OUTPUT_NAMES, and
`shearer_codegen.codegen_jacobian` translates them to C (`_jacobian.c`, API in `_jacobian.h`;
shearer_codegen.subset_c), so the two give the same bits; `derivatives` is x' alone (what
fmi2GetDerivatives returns), the bits state_jacobian writes into its dx.

    derivatives(x, inputs, p, external, ref, dx)
    state_jacobian(x, inputs, p, external, ref, dx, dfdx, dfdu)
    output_jacobian(x, inputs, p, external, ref, dydx, dydu)

Row-major flat buffers: dfdx[10 i + k] = d x'_i / d x_k, dfdu[N_INPUTS i + k] = d x'_i / d inputs_k,
dydx[10 i + k], dydu[N_INPUTS i + k] for output i. dx receives x' = (qd, qdd) itself (the kernel's bits).
p: the parameters as given; with external true, k3 k4 c3 c4 are taken as 0 (as doStep does) and
inputs 4..9 drive the cylinders, else their columns are 0; tau_arm1, tau_arm2 act either way.

ref: None, the impedance port acts about the strokes of x itself, as at a communication point and
in Model Exchange: then F_port = F_cyl whatever x, K_cyl, C_cyl are, so the K_cyl/C_cyl columns
and dF_hyd/dx are 0. Or the 4 strokes s_k1, s_dot_k1, s_k2, s_dot_k2 (m, m/s) the impedance acts
about, held: the derivatives inside a co-simulation step that started there, the impedance's
K_cyl ds/dx + C_cyl ds_dot/dx included (outputs: those doStep writes at the step's end).

`jacobians(x, inputs, params, external=False, ref=None)` returns them as numpy arrays.
"""
from __future__ import annotations

import numpy as np

from ._jacobian import COLUMNS, accelerations_jacobian_into, observables_jacobian_into, port_forces_jacobian_into
from ._kernel import accelerations_into
from .dostep import (ARM, INPUTS, N_INPUTS, N_LOADS, N_OBSERVABLES, N_OUTPUTS, N_PARAMS, N_STATES, PORT,
                     PORT_ARM, _F_HYD, _N_PORT_INPUTS as N_PORT_INPUTS, _effective_params)

N_PORT = len(PORT)   # the kernel's port vector: the hydraulic port's 10 values, tau_arm1, tau_arm2
N_COLUMNS = len(COLUMNS)   # _jacobian.COLUMNS: q, qd, f, port
N_FORCE_COLUMNS = N_STATES + N_PORT   # port_forces_jacobian_into's z: q, qd, port
INPUT_COLUMNS = tuple(COLUMNS.index(name) for name in INPUTS)   # each input's column of d(qdd)/dz


# The three functions below and _port_of are written in the subset that shearer_codegen.subset_c
# translates (annotated; ref: an optional array, None: C's NULL): _jacobian.c's
# shearer_derivatives, shearer_state_jacobian, shearer_output_jacobian are these, translated.

def _port_of(inputs: list, external: int, ref: list, port: list) -> None:
    """The kernel's port from the inputs, its impedance about ref (None: about x, F_port = F_cyl)."""
    for i in range(N_PORT):
        port[i] = 0.0
    for i in range(N_INPUTS - ARM):   # the arm torques act whatever the hydraulics
        port[PORT_ARM + i] = inputs[ARM + i]
    if not external:
        return
    port[0] = inputs[N_LOADS]
    port[1] = inputs[N_LOADS + 1]
    if ref is not None:
        for i in range(2, 6):
            port[i] = inputs[N_LOADS + i]
        for i in range(4):
            port[6 + i] = ref[i]


def derivatives(x: list, inputs: list, p: list, external: int, ref: list, dx: list) -> None:
    """x' = (qd, qdd) alone, into dx: the kernel's accelerations with the port built as for the
    derivatives (the bits state_jacobian writes into its dx)."""
    q: list = [0.0] * N_PARAMS
    port: list = [0.0] * N_PORT
    acc: list = [0.0] * 5
    _effective_params(p, external, q)
    _port_of(inputs, external, ref, port)
    accelerations_into(x, inputs, port, q, acc)
    for i in range(5):
        dx[i] = x[5 + i]
        dx[5 + i] = acc[i]


def state_jacobian(x: list, inputs: list, p: list, external: int, ref: list, dx: list, dfdx: list,
                   dfdu: list) -> None:
    """x' and its derivatives by the states and the inputs (see the module docstring)."""
    q: list = [0.0] * N_PARAMS
    port: list = [0.0] * N_PORT
    acc: list = [0.0] * 5
    jac: list = [0.0] * (5 * N_COLUMNS)
    _effective_params(p, external, q)
    _port_of(inputs, external, ref, port)
    accelerations_jacobian_into(x, inputs, port, q, acc, jac)
    for i in range(5):
        dx[i] = x[5 + i]
        dx[5 + i] = acc[i]
    for i in range(5):
        for k in range(N_STATES):
            dfdx[10 * i + k] = 1.0 if k == 5 + i else 0.0
            dfdx[10 * (5 + i) + k] = jac[N_COLUMNS * i + k]
        for k in range(N_INPUTS):
            dfdu[N_INPUTS * i + k] = 0.0
            used: int = k < N_LOADS or k >= ARM or (external and (k < N_LOADS + 2 or ref is not None))
            dfdu[N_INPUTS * (5 + i) + k] = jac[N_COLUMNS * i + INPUT_COLUMNS[k]] if used else 0.0


def output_jacobian(x: list, inputs: list, p: list, external: int, ref: list, dydx: list, dydu: list) -> None:
    """The outputs' derivatives by the states and the inputs (see the module docstring)."""
    q: list = [0.0] * N_PARAMS
    port: list = [0.0] * N_PORT
    obs: list = [0.0] * (N_OBSERVABLES * 10)
    forces: list = [0.0] * (2 * N_FORCE_COLUMNS)
    _effective_params(p, external, q)
    observables_jacobian_into(x, q, obs)
    for i in range(N_OUTPUTS):
        for k in range(N_STATES):
            dydx[10 * i + k] = (1.0 if i == k else 0.0) if i < 10 else obs[10 * (i - 10) + k]
        for k in range(N_INPUTS):
            dydu[N_INPUTS * i + k] = 0.0
    if external:   # F_hyd is minus the port's force (dostep.outputs, do_step)
        _port_of(inputs, external, ref, port)
        port_forces_jacobian_into(x, port, q, forces)
        for i in range(2):
            row: int = _F_HYD + i
            for k in range(N_STATES):
                dydx[10 * row + k] = -forces[N_FORCE_COLUMNS * i + k] if ref is not None else 0.0
            for k in range(N_PORT_INPUTS):
                dydu[N_INPUTS * row + N_LOADS + k] = \
                    -forces[N_FORCE_COLUMNS * i + 10 + k] if ref is not None or k == i else 0.0


def jacobians(x, inputs, params, external=False, ref=None):
    """(dx, A, B, C, D) as numpy arrays: x' (10,), dx'/dx (10, 10), dx'/dinputs (10, N_INPUTS),
    doutputs/dx (N_OUTPUTS, 10), doutputs/dinputs (N_OUTPUTS, N_INPUTS). inputs: the 4 loads, or all
    INPUTS; params: a ShearerParams or its tuple."""
    x = [float(v) for v in np.asarray(x, dtype=float).reshape(N_STATES)]
    values = [float(v) for v in np.asarray(inputs, dtype=float).reshape(-1)]
    if len(values) not in (N_LOADS, N_INPUTS):
        raise ValueError(f"inputs must hold the {N_LOADS} loads or all {N_INPUTS} INPUTS, got {len(values)}")
    values += [0.0] * (N_INPUTS - len(values))
    p = params.as_tuple() if hasattr(params, "as_tuple") else tuple(float(v) for v in params)
    ref = None if ref is None else [float(v) for v in np.asarray(ref, dtype=float).reshape(4)]
    dx, A, B = [0.0] * N_STATES, [0.0] * 100, [0.0] * (N_STATES * N_INPUTS)
    C, D = [0.0] * (N_OUTPUTS * N_STATES), [0.0] * (N_OUTPUTS * N_INPUTS)
    state_jacobian(x, values, p, external, ref, dx, A, B)
    output_jacobian(x, values, p, external, ref, C, D)
    return (np.array(dx), np.array(A).reshape(N_STATES, N_STATES), np.array(B).reshape(N_STATES, N_INPUTS),
            np.array(C).reshape(N_OUTPUTS, N_STATES), np.array(D).reshape(N_OUTPUTS, N_INPUTS))
