"""Equilibrium modes of any FMI 2.0 or 3.0 Model Exchange FMU (`shearer modes --fmu`).

The model is anything with the interface of `shearer_host.model_exchange.ModelExchange`:
`states` (one `State` per continuous state), `derivatives(x)`, `get_states()`,
`provides_directional_derivative` and `directional_derivative(seed, x)`. Nothing here
knows the shearer: the FMU's own state derivatives are the equations.

1. **Equilibrium** (`find_equilibrium`): Newton's method on x' = f(x) = 0 over all the
   states, from the FMU's start state or a given one, with the Jacobian below, a
   least-squares step (a mechanism makes the Jacobian singular) and backtracking on
   max |x'|. Converged when max |x'| <= tol (default `analysis.RESIDUAL_TOL`).
2. **Linearisation** (`linearize`): A = dx'/dx, column by column, through
   fmi2/fmi3GetDirectionalDerivative when the FMU declares providesDirectionalDerivative(s)
   ("directional"), else by central differences through fmi2SetContinuousStates /
   fmi2GetDerivatives ("differences"), step eps^(1/3) max(|x_j|, nominal_j) (the
   state's declared nominal: the scale on which it varies), with the estimate
   error = max |A(h) - A(2h)| / max |A| as `analysis.linearize` gives.
3. **Positions and rates** (`rate_pairs`): state i is a position with rate j when
   x_i' = x_j: x_i''s variable is declared (ModelStructure's `<Derivatives>`) to depend
   on x_j alone, or is x_j's own variable, or (dependencies not declared) its row of A
   has one entry; and that row of A is exactly e_j (to `PAIR_TOL`). A mechanical FMU's
   states are all such pairs; its mode shapes are the positions' part of the
   eigenvectors and a zero pair is one mechanism (`analysis.eigenmodes`). Any other
   FMU's shapes are whole eigenvectors over the states that are not rates.
4. **Modes**: `analysis.eigenmodes`, as `shearer modes` reports them (frequency,
   damping ratio, kind, shape scaled so its largest lever-weighted component is 1).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .analysis import RESIDUAL_TOL, eigenmodes

MAX_NEWTON = 200
PAIR_TOL = 1e-8      # |A[i, j] - 1| and |A[i, k != j]| for x_i' = x_j (differences of a linear row: ~1e-11)
_CBRT_EPS = np.finfo(float).eps ** (1.0 / 3.0)
METHODS = ("auto", "directional", "differences")


@dataclass(frozen=True)
class FmuLinearization:
    """A = dx'/dx (n x n) at x_eq; method "directional" (step None, error 0.0: the FMU's
    own derivatives) or "differences" (central, step (n,), error: see the module docstring)."""

    A: np.ndarray
    x_eq: np.ndarray
    method: str
    step: np.ndarray | None
    error: float


@dataclass(frozen=True)
class Equilibrium:
    """x (the states), residual max |x'| there, Newton iterations, converged (residual <= tol)."""

    x: np.ndarray
    residual: float
    iterations: int
    converged: bool
    message: str


@dataclass(frozen=True)
class FmuModes:
    """What `fmu_modes` found: the equilibrium, A there, the (position, rate) pairs, the
    shape's states (shape_rows, their names and levers), and the modes (`analysis.Mode`)."""

    equilibrium: Equilibrium
    linearization: FmuLinearization
    pairs: tuple
    shape_rows: tuple
    shape_names: tuple
    levers: np.ndarray
    modes: list


def _method(model, method) -> str:
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if method == "auto":
        return "directional" if model.provides_directional_derivative else "differences"
    if method == "directional" and not model.provides_directional_derivative:
        raise ValueError("the FMU does not declare providesDirectionalDerivative")
    return method


def default_step(model, x) -> np.ndarray:
    """Central-difference steps eps^(1/3) max(|x_j|, nominal_j)."""
    nominal = np.array([s.nominal for s in model.states])
    return _CBRT_EPS * np.maximum(np.abs(np.asarray(x, dtype=float)), np.abs(nominal))


def _differences(model, x, step):
    n = x.size
    A = np.empty((n, n))
    for j in range(n):
        dx = np.zeros(n)
        dx[j] = step[j]
        A[:, j] = (model.derivatives(x + dx) - model.derivatives(x - dx)) / (2 * step[j])
    model.set_states(x)
    return A


def linearize(model, x, method="auto", step=None) -> FmuLinearization:
    """A = dx'/dx at the states x (see the module docstring)."""
    x = np.asarray(x, dtype=float).copy()
    method = _method(model, method)
    if method == "directional":
        model.set_states(x)
        A = np.column_stack([model.directional_derivative(seed) for seed in np.eye(x.size)])
        return FmuLinearization(A, x, method, None, 0.0)
    step = default_step(model, x) if step is None else np.broadcast_to(np.asarray(step, float), x.shape).copy()
    A = _differences(model, x, step)
    scale = np.max(np.abs(A))
    error = float(np.max(np.abs(A - _differences(model, x, 2 * step))) / scale) if scale > 0 else 0.0
    return FmuLinearization(A, x, method, step, error)


def find_equilibrium(model, x0=None, *, tol=RESIDUAL_TOL, method="auto",
                     max_iterations=MAX_NEWTON) -> Equilibrium:
    """A root of x' = f(x) by Newton from x0 (default: the FMU's start state): least-squares
    steps, halved until |x'| (2-norm) falls by the Armijo fraction, until no step lowers it
    (round-off) or x' = 0. Converged when then max |x'| <= tol."""
    x = np.asarray(model.get_states() if x0 is None else x0, dtype=float).copy()
    if x.shape != (len(model.states),):
        raise ValueError(f"a start state of {x.size} values, where the FMU has {len(model.states)} states")
    f = model.derivatives(x)
    norm = float(np.linalg.norm(f))
    iterations = 0
    while iterations < max_iterations and norm > 0.0 and np.isfinite(norm):
        lin = linearize(model, x, method)
        # singular values below the Jacobian's own accuracy are zero (a mechanism, seen through noise)
        rcond = max(100.0 * lin.error, np.finfo(float).eps * x.size)
        dx = np.linalg.lstsq(lin.A, -f, rcond=rcond)[0]
        t = 1.0
        while t >= 2.0 ** -30:
            trial = x + t * dx
            f_trial = model.derivatives(trial)
            norm_trial = float(np.linalg.norm(f_trial))
            if norm_trial <= (1.0 - 1e-4 * t) * norm:
                break
            t *= 0.5
        else:   # no step lowers |x'|: at round-off, or stuck
            break
        x, f, norm = trial, f_trial, norm_trial
        iterations += 1
    model.set_states(x)
    residual = float(np.max(np.abs(f)))
    converged = bool(residual <= tol)
    message = (f"max |x'| = {residual:.1e} after {iterations} Newton steps" if converged else
               f"no equilibrium from this start: max |x'| = {residual:.3g} > {tol:g} after {iterations} "
               "Newton steps (give another start state)")
    return Equilibrium(x, residual, iterations, converged, message)


def rate_pairs(states, A, tol=PAIR_TOL) -> tuple:
    """(position, rate) index pairs: x_position' = x_rate (see the module docstring)."""
    A = np.asarray(A, dtype=float)
    n = len(states)
    pairs, rates = [], set()
    vr_index = {s.vr: k for k, s in enumerate(states)}
    for i, state in enumerate(states):
        if state.derivative_vr in vr_index:          # x_i' is x_j's own variable
            candidate = vr_index[state.derivative_vr]
        elif state.depends_on is not None:
            if state.on_inputs or len(state.depends_on) != 1:
                continue
            candidate = state.depends_on[0]
        else:
            nonzero = [k for k in range(n) if abs(A[i, k]) > tol]
            if len(nonzero) != 1:
                continue
            candidate = nonzero[0]
        row = A[i].copy()
        row[candidate] -= 1.0
        if candidate != i and candidate not in rates and np.max(np.abs(row)) <= tol:
            pairs.append((i, candidate))
            rates.add(candidate)
    positions = {p for p, _ in pairs}
    return tuple((p, r) for p, r in pairs if r not in positions)   # a rate is no one's position


def fmu_modes(model, x0=None, *, method="auto", tol=RESIDUAL_TOL, levers=None,
              max_iterations=MAX_NEWTON) -> FmuModes:
    """Equilibrium, linearisation and modes (see the module docstring). levers: name ->
    length (m) turning a shape component into a displacement (default 1 for every state).
    Raises ValueError if no equilibrium is found from x0."""
    equilibrium = find_equilibrium(model, x0, tol=tol, method=method, max_iterations=max_iterations)
    if not equilibrium.converged:
        raise ValueError(equilibrium.message)
    lin = linearize(model, equilibrium.x, method)
    pairs = rate_pairs(model.states, lin.A)
    rates = {r for _, r in pairs}
    rows = tuple(i for i in range(len(model.states)) if i not in rates)
    names = tuple(model.states[i].name for i in rows)
    lever = np.array([float((levers or {}).get(name, 1.0)) for name in names])
    found = eigenmodes(lin.A, np.array(rows), lever, names, paired=bool(pairs))
    return FmuModes(equilibrium, lin, pairs, rows, names, lever, found)
