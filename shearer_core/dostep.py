"""One FMI doStep of the shearer in one call (issue 12): checks, RK4 substeps, bounds, outputs.

`do_step` does everything a normal doStep does after the step size and time
are accepted (`stepper.checked_step`): it checks the inputs in use (finite,
|value| <= MAX_INPUT) and their time derivatives (finite, within
MAX_INPUT_DERIVATIVE), runs n RK4 substeps of H/n with the inputs and the
hydraulic port held, or extrapolated from their derivatives when any is
non-zero (`integrator.advance_held`), checks the resulting state
exactly as `model.state_problem` does, and writes the outputs (OUTPUT_NAMES
order: q, qd, OBSERVABLES) into a preallocated buffer. It returns a status
code and, on a refusal, where it failed; it never raises and never builds a
message: a Python caller builds the message on that slow path from the code
(`stepper.HeldInputStepper` runs the very checks that make today's messages).

Plain Python on scalars and indexable buffers (lists, or float64 numpy arrays
when `shearer_core.backend` compiles it with numba), no allocation with
arrays. Written in the subset shearer_codegen.subset_c translates: the C doStep
(`shearer_core/_dostep.c`, API in `_dostep.h`) is these functions translated,
so the three give the same bits.

    status = do_step(x, H, n, inputs, derivatives, p, external, outputs, work, where)

x: the 10 states (q then qd), replaced by the new state on OK only; H (s),
n: the communication step and its substep count; inputs: INPUTS (10 values:
f1..f4 in N, F_cyl1 F_cyl2 in N, K_cyl1 C_cyl1 K_cyl2 C_cyl2 in N/m, N.s/m, tau_arm1 tau_arm2
in N m: the drives' reaction on the arms, always in use and held over the step);
derivatives: N_DERIVATIVE_ORDERS x N_INPUTS values, one row per order (C:
NULL for none), the inputs' time derivatives at the step's start t_k (FMI's
fmi2SetRealInputDerivatives: "set with respect to the beginning of a
communication time step"): a stage at t_k + tau sees u + tau (u' + 0.5 tau u'')
for the RATED inputs in use (f1..f4; F_cyl1, F_cyl2 with external); those of
K, C and tau_arm are not read (the impedance and the arm torques are held over a
step); all of them zero
is the held step, bit for bit;
p: the parameters in ShearerParams field order, as given (with external
true, k3 k4 c3 c4 are taken as 0 and inputs 4..9 drive the cylinders; else
inputs 4..9 are ignored); outputs: N_OUTPUTS values, written on OK only;
work: scratch of WORK_ROWS rows of WORK_COLS (C: WORK_SIZE doubles, the
same rows one after another); after STATE_REFUSED, work row ROW_TRIAL holds
the refused state; where: one integer, set on a refusal.

Status: OK; INPUT_NOT_FINITE or INPUT_TOO_LARGE, where = the input's index;
DERIVATIVE_NOT_FINITE or DERIVATIVE_TOO_LARGE, where = its index in
derivatives (DERIVATIVE_NAMES: order - 1 times N_INPUTS plus the input's);
STATE_REFUSED, where = the failed state check (STATE_CHECKS, in the order
of model.state_problem).

Beside it, the other decisions an FMU makes around a step, defined once here
and translated to C likewise (the native FMU's layer calls them):
`check_state` (a state without a step: initialization, restore),
`time_matches` (a doStep's time against the model's), `substep_count`
(n from H and rk4_max_step, or 0 when that is too many) and
the hydraulic port's referral (`refer_port`, `next_reference`, the rule of
hydraulics.PortReference).
"""
from __future__ import annotations

import math

from ._kernel import (OBSERVABLES, PARAMETERS, PORT, observables_into, port_forces_into, port_strokes_into,
                      state_lengths_into)
from . import integrator
from .integrator import N_RATED, N_STATES, STAGE_ROWS, advance_held, held_rows, rk4_step
from .model import CYLINDER_MIN, RATE_LIMITS, ROCKER_LIMIT, THETA_LIMIT, WALKING_RANGE

INPUTS = ("f1", "f2", "f3", "f4", "F_cyl1", "F_cyl2", "K_cyl1", "C_cyl1", "K_cyl2", "C_cyl2", "tau_arm1", "tau_arm2")
INPUT_UNITS = ("N", "N", "N", "N", "N", "N", "N/m", "N.s/m", "N/m", "N.s/m", "N.m", "N.m")
N_INPUTS = len(INPUTS)
assert integrator.N_INPUTS == N_INPUTS, "advance_held's rows of rates are one value per input"
N_LOADS = 4                 # f1..f4, always in use; the hydraulic port only with external hydraulics
ARM = INPUTS.index("tau_arm1")   # tau_arm1, tau_arm2 (N m): always in use, held over a step
PORT_ARM = PORT.index("tau_arm1")   # where they are in the kernel's port: after the strokes
assert INPUTS[ARM:] == PORT[PORT_ARM:] == ("tau_arm1", "tau_arm2")
N_PARAMS = len(PARAMETERS)
N_OBSERVABLES = len(OBSERVABLES)
N_OUTPUTS = N_STATES + N_OBSERVABLES
MAX_INPUT = 1e12            # no drum or cylinder force, stiffness or damping comes near it
# Input derivatives (fmi2SetRealInputDerivatives): orders 1 and 2, FMI's `order` argument.
N_DERIVATIVE_ORDERS = 2
N_DERIVATIVES = N_DERIVATIVE_ORDERS * N_INPUTS
RATED = INPUTS[:N_RATED]    # f1..f4, F_cyl1, F_cyl2: whose derivatives a step uses
assert RATED == ("f1", "f2", "f3", "f4", "F_cyl1", "F_cyl2")
# |u'| and |u''| limits: MAX_INPUT reached from zero within 1 ms (no force changes faster:
# beyond is a unit slip or garbage). Per order: N/s, N/s2.
MAX_INPUT_DERIVATIVE = (1e15, 2e18)
DERIVATIVE_NAMES = tuple(f"der({name})" for name in INPUTS) + tuple(f"der({name},2)" for name in INPUTS)
DERIVATIVE_UNITS = tuple(f"{unit}/s" for unit in INPUT_UNITS) + tuple(f"{unit}/s2" for unit in INPUT_UNITS)
# A doStep may not ask for more substeps than this (~a minute of CPU at worst):
# a larger count is a unit slip in H or rk4_max_step, not a simulation.
MAX_SUBSTEPS = 10_000_000
TIME_TOLERANCE = 1e-9           # relative (absolute below 1 s): a doStep's time vs the model's
SUBSTEP_ROUNDING = 1.0 - 1e-12   # so that 1e-3 / 1e-4 (10.000000000000002) is 10 substeps, not 11

OK, INPUT_NOT_FINITE, INPUT_TOO_LARGE, STATE_REFUSED = 0, 1, 2, 3
DERIVATIVE_NOT_FINITE, DERIVATIVE_TOO_LARGE = 4, 5
SOURCE_ENDED = 6   # do_step_sourced: the stage source ended the step (where: the source's)
# What `where` means after STATE_REFUSED (model.state_problem's checks, in its order).
STATE_CHECKS = (tuple(f"state x[{i}] is not finite" for i in range(N_STATES))
                + ("|theta| >= 45 deg", "rocker 1 passes the vertical", "rocker 2 passes the vertical",
                   "walking unit 1 length outside (0.1 h, 10 h)", "walking unit 2 length outside (0.1 h, 10 h)",
                   "cylinder 1 shorter than 0.1 b1", "cylinder 2 shorter than 0.1 b2")
                + tuple(f"rate x[{5 + i}] beyond {limit:g}" for i, limit in enumerate(RATE_LIMITS)))

# Scratch rows: 0..5 the RK4's (integrator.rk4_step), then ours, then advance_held's stage inputs.
ROW_TRIAL, ROW_NEW, ROW_PORT, ROW_PARAMS, ROW_OBS, ROW_END, ROW_STAGES = 6, 7, 8, 9, 10, 11, 12
WORK_ROWS = ROW_STAGES + STAGE_ROWS
WORK_COLS = max(N_STATES, N_PARAMS, N_OBSERVABLES)
WORK_SIZE = WORK_ROWS * WORK_COLS

_K3, _K4, _C3, _C4 = (PARAMETERS.index(name) for name in ("k3", "k4", "c3", "c4"))
_H_WALK, _ALPHA1, _ALPHA2, _B1 = (PARAMETERS.index(name) for name in ("h", "alpha1", "alpha2", "b1"))
assert PARAMETERS.index("b2") == _B1 + 1 and _ALPHA2 == _ALPHA1 + 1
_F_HYD = N_STATES + OBSERVABLES.index("F_hyd1")
_WALK_LOW, _WALK_HIGH = WALKING_RANGE
_N_PORT_INPUTS = ARM - N_LOADS   # the hydraulic port's F_cyl, K_cyl, C_cyl (inputs 4..9)

# The hydraulic port (hydraulics.PortReference): the outputs the cylinders are handed, in
# this order, and where each cylinder's F_cyl, K_cyl, C_cyl are in INPUTS.
STROKES = ("s3", "s3_dot", "s4", "s4_dot")
STROKE_OUTPUTS = tuple(N_STATES + OBSERVABLES.index(name) for name in STROKES)
PORT_SLOTS = tuple(tuple(INPUTS.index(f"{kind}_cyl{i}") for i in (1, 2)) for kind in ("F", "K", "C"))


# The functions below are written in the subset that shearer_codegen.subset_c translates to C
# (annotated; `rows`: work, rows of WORK_COLS in C; `longs`: where, one C long; callees first):
# _dostep.c's functions are these, translated, the one source of the doStep in Python, numba
# and C. The C names: _dostep.h.

def _input_code(value: float) -> int:
    """OK, or why an input value cannot drive a step: INPUT_NOT_FINITE, INPUT_TOO_LARGE."""
    if not math.isfinite(value):
        return INPUT_NOT_FINITE
    if abs(value) > MAX_INPUT:
        return INPUT_TOO_LARGE
    return OK


def _effective_params(p: list, external: int, q: list) -> None:
    """q = p, with the cylinders' k3 k4 c3 c4 zeroed when they are external."""
    for i in range(N_PARAMS):
        q[i] = p[i]
    if external:
        q[_K3] = 0.0
        q[_K4] = 0.0
        q[_C3] = 0.0
        q[_C4] = 0.0


def _coordinates_code(x: list, p: list) -> int:
    """state_code's checks before the lengths: x finite, theta, the rockers (-1: all pass)."""
    for i in range(N_STATES):
        if not math.isfinite(x[i]):
            return i
    if abs(x[2]) >= THETA_LIMIT:
        return N_STATES
    for i in range(2):
        if abs(p[_ALPHA1 + i] + x[3 + i]) > ROCKER_LIMIT:
            return N_STATES + 1 + i
    return -1


def _lengths_code(x: list, p: list, obs: list) -> int:
    """state_code's checks after them, given s1..s4 in obs[0:4]: the walking springs' lengths,
    the cylinders, then the rates (-1: all pass)."""
    h: float = p[_H_WALK]
    for i in range(2):
        length: float = h + obs[i]
        if not (_WALK_LOW * h < length and length < _WALK_HIGH * h):
            return N_STATES + 3 + i
    for i in range(2):
        b: float = p[_B1 + i]
        if b + obs[2 + i] <= CYLINDER_MIN * b:
            return N_STATES + 5 + i
    for i in range(5):
        if abs(x[5 + i]) >= RATE_LIMITS[i]:
            return N_STATES + 7 + i
    return -1


def state_code(x: list, p: list, obs: list) -> int:
    """-1 if state x passes model.state_problem's checks, else the index in STATE_CHECKS
    of the first that fails. Writes the observables of x into obs once x is finite (a
    step's outputs)."""
    code: int = _coordinates_code(x, p)
    if code >= 0:
        return code
    observables_into(x, p, obs)
    return _lengths_code(x, p, obs)


def checked_code(x: list, q: list, lengths: list) -> int:
    """state_code's verdict on state x under the effective parameters q, from s1..s4 alone
    (written into lengths): a check with no outputs to write (check_state, and simulate's of
    every step, trajectory_check)."""
    code: int = _coordinates_code(x, q)
    if code >= 0:
        return code
    state_lengths_into(x, q, lengths)
    return _lengths_code(x, q, lengths)


def _start(x: list, inputs: list, p: list, external: int, work: rows, where: longs) -> int:
    """A step's beginning: the inputs in use checked (where = the first refused), the
    effective parameters into work[ROW_PARAMS], the port held at the inputs' (the hydraulic
    part zero unless external; the arm torques always) into work[ROW_PORT], x copied into
    work[ROW_TRIAL]."""
    for i in range(N_INPUTS):
        if i < N_LOADS or i >= ARM or external:
            status: int = _input_code(inputs[i])
            if status != OK:
                where[0] = i
                return status
    _effective_params(p, external, work[ROW_PARAMS])
    port: list = work[ROW_PORT]
    for i in range(_N_PORT_INPUTS):
        port[i] = inputs[N_LOADS + i] if external else 0.0
    for i in range(N_INPUTS - ARM):   # the arm torques, after the port's strokes (_kernel.PORT)
        port[PORT_ARM + i] = inputs[ARM + i]
    trial: list = work[ROW_TRIAL]
    for i in range(N_STATES):
        trial[i] = x[i]
    return OK


def _finish(x: list, external: int, outputs: list, work: rows, where: longs) -> int:
    """A step's end: the state reached (work[ROW_TRIAL]) checked; if it passes, it becomes x
    and the outputs are written (with external, F_hyd is minus the port's force at the end,
    with the port of the last RK4 stage: work row ROW_STAGES + 5)."""
    trial: list = work[ROW_TRIAL]
    q: list = work[ROW_PARAMS]
    obs: list = work[ROW_OBS]
    code: int = state_code(trial, q, obs)
    if code >= 0:
        where[0] = code
        return STATE_REFUSED
    for i in range(N_STATES):
        x[i] = trial[i]
        outputs[i] = trial[i]
    for i in range(N_OBSERVABLES):
        outputs[N_STATES + i] = obs[i]
    if external:   # the cylinders are the host's: F_hyd is minus the port's force at the step's end,
        end: list = work[ROW_END]   # F_cyl as its last stage saw it (held, extrapolated or set in an update)
        port_forces_into(trial, work[ROW_STAGES + STAGE_ROWS - 1], q, end)
        outputs[_F_HYD] = -end[0]
        outputs[_F_HYD + 1] = -end[1]
    return OK


def derivatives_in_use(derivatives: list, external: int, where: longs) -> int:
    """How many inputs a step extrapolates (advance_held's n_rated): 0 if none are given
    (None; C: NULL) or every derivative in use is zero (the held step), else 4 (the loads)
    or 6 (with the port's forces, external). Minus DERIVATIVE_NOT_FINITE or
    DERIVATIVE_TOO_LARGE, where = the derivative's index, for one that is not finite or
    beyond MAX_INPUT_DERIVATIVE."""
    if derivatives is None:
        return 0
    n_used: int = N_RATED if external else N_LOADS
    moving: int = 0
    for k in range(N_DERIVATIVE_ORDERS):
        limit: float = MAX_INPUT_DERIVATIVE[0] if k == 0 else MAX_INPUT_DERIVATIVE[1]
        for i in range(n_used):
            value: float = derivatives[k * N_INPUTS + i]
            if not math.isfinite(value):
                where[0] = k * N_INPUTS + i
                return -DERIVATIVE_NOT_FINITE
            if abs(value) > limit:
                where[0] = k * N_INPUTS + i
                return -DERIVATIVE_TOO_LARGE
            if value != 0.0:
                moving = 1
    return n_used if moving else 0


def do_step(x: list, H: float, n: int, inputs: list, derivatives: list, p: list, external: int, outputs: list,
            work: rows, where: longs) -> int:
    """One doStep (see the module docstring); returns OK or a refusal status."""
    status: int = _start(x, inputs, p, external, work, where)
    if status != OK:
        return status
    n_rated: int = derivatives_in_use(derivatives, external, where)
    if n_rated < 0:
        return -n_rated
    # The loads are inputs[0:4]: the kernel reads f[0..3] only.
    advance_held(work[ROW_TRIAL], H / n, n, inputs, derivatives, n_rated, work[ROW_PORT], work[ROW_PARAMS],
                 work[ROW_NEW], work, ROW_STAGES)
    return _finish(x, external, outputs, work, where)


def do_step_sourced(x: list, H: float, n: int, inputs: list, source: stage_source, p: list, external: int,
                    outputs: list, work: rows, where: longs) -> int:
    """do_step with the inputs inside the step from `source` (FMI 3.0's intermediate update).

    Instead of held or extrapolated: the step starts from inputs (checked as do_step checks
    them), and at each other stage time, in time order, t_k + tau with tau = (j + 1/2) h and
    (j + 1) h in substep j, `source(tau, stage, where)` writes the RATED inputs in use there
    into stage[0:4] (f1..f4) or stage[0:6] (with F_cyl1, F_cyl2, external) and returns OK,
    or a status that ends the step (its where). Each value is checked as an input (INPUT_NOT_FINITE,
    INPUT_TOO_LARGE: where = its index). A source giving u + tau (u' + 0.5 tau u'') gives
    do_step's bits with those derivatives. Pure Python (not compiled); C: a function pointer
    and its env (the FMU's)."""
    status: int = _start(x, inputs, p, external, work, where)
    if status != OK:
        return status
    n_used: int = N_RATED if external else N_LOADS
    stage: list = [0.0] * N_RATED
    trial: list = work[ROW_TRIAL]
    port: list = work[ROW_PORT]
    q: list = work[ROW_PARAMS]
    h: float = H / n
    held_rows(trial, inputs, port, q, work, ROW_STAGES)
    for j in range(n):
        if j > 0:   # the last substep's end is this one's start
            for i in range(N_LOADS):
                work[ROW_STAGES][i] = work[ROW_STAGES + 2][i]
            for i in range(_N_PORT_INPUTS):
                work[ROW_STAGES + 3][i] = work[ROW_STAGES + 5][i]
        for k in range(1, 3):
            tau: float = (j + 0.5 * k) * h
            status = source(tau, stage, where)
            if status != OK:
                return status
            for i in range(n_used):
                status = _input_code(stage[i])
                if status != OK:
                    where[0] = i
                    return status
                if i < N_LOADS:
                    work[ROW_STAGES + k][i] = stage[i]
                else:
                    work[ROW_STAGES + 3 + k][i - N_LOADS] = stage[i]
        rk4_step(trial, h, work[ROW_STAGES], work[ROW_STAGES + 1], work[ROW_STAGES + 2], work[ROW_STAGES + 3],
                 work[ROW_STAGES + 4], work[ROW_STAGES + 5], q, work[ROW_NEW], work)
        for i in range(N_STATES):
            trial[i] = work[ROW_NEW][i]
    return _finish(x, external, outputs, work, where)


def check_state(x: list, p: list, external: int, work: rows, where: longs) -> int:
    """OK if state x passes do_step's state checks (model.state_problem's) with the
    parameters as do_step takes them, else STATE_REFUSED with where = the index in
    STATE_CHECKS: an initial or restored state, checked without a step."""
    q: list = work[ROW_PARAMS]
    _effective_params(p, external, q)
    code: int = checked_code(x, q, work[ROW_OBS])
    if code >= 0:
        where[0] = code
        return STATE_REFUSED
    return OK


def time_matches(t: float, model_time: float) -> int:
    """Whether a doStep at t starts at the model time (to 1e-9 of it, at least 1e-9 s)."""
    return math.isfinite(t) and abs(t - model_time) <= TIME_TOLERANCE * max(1.0, abs(model_time))


def substep_count(H: float, max_step: float) -> int:
    """ceil(H / max_step), robust to round-off (1e-3 / 1e-4 is 10, not 11), at least 1;
    0 when that is more than MAX_SUBSTEPS (or not a number: an overflowed ratio)."""
    ratio: float = H / max_step * SUBSTEP_ROUNDING
    if not ratio <= MAX_SUBSTEPS:
        return 0
    if not ratio > 1.0:   # ceil would be 1 or less (or, of -inf, not an int)
        return 1
    return math.ceil(ratio)


def port_strokes(outputs: list, strokes: list) -> None:
    """strokes = the STROKES outputs (s3, s3_dot, s4, s4_dot: m, m/s) of an output vector."""
    for i in range(4):
        strokes[i] = outputs[STROKE_OUTPUTS[i]]


def refer_port(inputs: list, strokes: list, reference: list) -> None:
    """Move each cylinder's F_cyl in inputs from the point its numbers refer to
    (reference: s_ref1, s_dot_ref1, s_ref2, s_dot_ref2) to strokes, the step's start:
    F_cyl + K_cyl (s - s_ref) + C_cyl (s_dot - s_dot_ref). Left as they are when any
    F, K, C is unusable (not finite or beyond MAX_INPUT), for do_step to refuse by name."""
    for k in range(3):
        for i in range(2):
            value: float = inputs[PORT_SLOTS[k][i]]
            if not (math.isfinite(value) and abs(value) <= MAX_INPUT):
                return
    for i in range(2):
        inputs[PORT_SLOTS[0][i]] = (inputs[PORT_SLOTS[0][i]]
                                    + inputs[PORT_SLOTS[1][i]] * (strokes[2 * i] - reference[2 * i])
                                    + inputs[PORT_SLOTS[2][i]] * (strokes[2 * i + 1] - reference[2 * i + 1]))


def next_reference(strokes: list, H: float, reference: list) -> None:
    """After a step of H from strokes: where the cylinders, stepping from those strokes,
    evaluate (s + H s_dot, s_dot), the point their next numbers refer to."""
    for i in range(2):
        reference[2 * i] = strokes[2 * i] + H * strokes[2 * i + 1]
        reference[2 * i + 1] = strokes[2 * i + 1]


def outputs(x: list, inputs: list, p: list, external: int, out: list, work: rows) -> None:
    """The outputs of state x into out (initialization, state restore). With external,
    F_hyd is minus the port's force at x for a step starting there: -F_cyl."""
    q: list = work[ROW_PARAMS]
    _effective_params(p, external, q)
    obs: list = work[ROW_OBS]
    observables_into(x, q, obs)
    for i in range(N_STATES):
        out[i] = x[i]
    for i in range(N_OBSERVABLES):
        out[N_STATES + i] = obs[i]
    if external:
        port: list = work[ROW_PORT]
        end: list = work[ROW_END]
        for i in range(_N_PORT_INPUTS):
            port[i] = inputs[N_LOADS + i]
        port_strokes_into(x, q, end)
        for i in range(4):
            port[_N_PORT_INPUTS + i] = end[i]
        port_forces_into(x, port, q, end)
        out[_F_HYD] = -end[0]
        out[_F_HYD + 1] = -end[1]
