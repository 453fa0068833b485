"""Numeric model: thin numpy-facing wrappers over the generated kernel.

All physics comes from `_kernel.py` (generated from `derivation.py`); this
module only converts arguments and names the results.
"""
from __future__ import annotations

import math

import numpy as np

from . import _kernel
from .params import ShearerParams

COORDINATES = ("u", "w", "theta", "phi1", "phi2")
RATES = tuple(f"{name}_dot" for name in COORDINATES)
LOADS = ("f1", "f2", "f3", "f4")
OBSERVABLES = _kernel.OBSERVABLES
# Among the OBSERVABLES: walking units, cylinders, traction element (spec "Traction element").
ELEMENT_FORCES = ("F_walk1", "F_walk2", "F_hyd1", "F_hyd2", "F_trac1", "F_trac2")
assert set(ELEMENT_FORCES) <= set(OBSERVABLES)
_NO_CYLINDER_FORCE = (0.0, 0.0)

# The physical validity bounds of state_problem (docs/model.md), also used by the
# compiled doStep (shearer_core.dostep, and the C printed from it) that mirrors it.
THETA_LIMIT = math.pi / 4          # |theta| < 45 deg (rad)
ROCKER_LIMIT = math.pi / 2         # |alpha_i + phi_i| <= 90 deg (rad)
WALKING_RANGE = (0.1, 10.0)        # walking unit length h + s_i strictly inside (0.1 h, 10 h)
CYLINDER_MIN = 0.1                 # cylinder length b_i + s_{i+2} > 0.1 b_i
RATE_LIMITS = (100.0, 100.0, 1e3, 1e3, 1e3)   # |u'|, |w'| (m/s), |theta'|, |phi_i'| (rad/s), strictly below


def _vector(values, length, what):
    array = np.asarray(values, dtype=float).reshape(-1)
    if array.shape != (length,):
        raise ValueError(f"{what} must have {length} values, got {array.size}")
    return array


N_HYDRAULIC_PORT = _kernel.PORT.index("tau_arm1")   # the port's hydraulic values come first, then the arm torques


def port_vector(F_cyl, tau_arm=(0.0, 0.0)) -> list:
    """The kernel's port (_kernel.PORT): its 10-value hydraulic part from F_cyl, 2 held forces
    (N, the other 8 zero) or all 10 values (forces, K_cyl1 C_cyl1 K_cyl2 C_cyl2, strokes at the
    step's start s_k1 s_dot_k1 s_k2 s_dot_k2); then tau_arm = (tau_arm1, tau_arm2), the drives'
    reaction torques on the arms (N m, about +z; cutting-spec "Reaction on the machine")."""
    values = np.asarray(F_cyl, dtype=float).reshape(-1)
    if values.size == 2:
        hydraulic = values.tolist() + [0.0] * (N_HYDRAULIC_PORT - 2)
    else:
        hydraulic = _vector(values, N_HYDRAULIC_PORT, "F_cyl (2 forces or the 10-value port)").tolist()
    torques = _vector(tau_arm, 2, "tau_arm (tau_arm1, tau_arm2)")
    if not np.isfinite(torques).all():
        raise ValueError(f"tau_arm must be finite, got {torques.tolist()!r}")
    return hydraulic + torques.tolist()


def accelerations(q, qd, f, params: ShearerParams, F_cyl=_NO_CYLINDER_FORCE,
                  tau_arm=(0.0, 0.0)) -> np.ndarray:
    """Generalized accelerations qdd (m/s^2, rad/s^2), shape (5,).

    q = (u, w, theta, phi1, phi2) in m and rad, qd their rates, f = (f1, f2,
    f3, f4) the drum loads in N (world x, y on the left drum, then the right).
    F_cyl: forces of externally coupled cylinders (N, positive pushing longer),
    or the whole 10-value impedance port (see port_vector); tau_arm: the arm torques (N m).
    """
    out = [0.0] * 5
    _kernel.accelerations_into(_vector(q, 5, "q").tolist() + _vector(qd, 5, "qd").tolist(),
                               _vector(f, 4, "f").tolist(), port_vector(F_cyl, tau_arm),
                               params.as_tuple(), out)
    return np.array(out)


def observables(q, qd, params: ShearerParams) -> dict:
    """Named OBSERVABLES at one state: deformations, their rates, drum motion, energies."""
    out = [0.0] * len(OBSERVABLES)
    _kernel.observables_into(_vector(q, 5, "q").tolist() + _vector(qd, 5, "qd").tolist(),
                             params.as_tuple(), out)
    return dict(zip(OBSERVABLES, out))


def energies(q, qd, params: ShearerParams) -> tuple:
    """(T, U): kinetic and potential energy in J."""
    values = observables(q, qd, params)
    return values["E_kin"], values["E_pot"]


def deformations(q, params: ShearerParams) -> np.ndarray:
    """Element deformations (s1, s2, s3, s4) in m: walking units 1, 2, cylinders 1, 2."""
    values = observables(q, np.zeros(5), params)
    return np.array([values[f"s{j}"] for j in range(1, 5)])


def points(q, params: ShearerParams) -> dict:
    """World (x, y) in m of the points that draw the machine (kernel POINTS):
    body corners, hinges, drums, cylinder ends and bases, walking unit ends."""
    out = [0.0] * (2 * len(_kernel.POINTS))
    _kernel.points_into(_vector(q, 5, "q").tolist(), params.as_tuple(), out)
    return {name: (out[2 * i], out[2 * i + 1]) for i, name in enumerate(_kernel.POINTS)}


def dissipated_power(s_dot, params: ShearerParams, hydraulics=True) -> np.ndarray:
    """2 D = sum_j c_j (ds_j/dt)^2 (W); without the cylinders when they are external.

    s_dot: the element deformation rates (m/s), (..., 4) for s1..s4, or (..., 6)
    for s1..s6 with the traction element's; with 4 the element must be undamped
    (c5 = c6 = 0), else its share would be silently missing."""
    s_dot = np.asarray(s_dot, dtype=float)
    c = [params.c1, params.c2, params.c3 if hydraulics else 0.0, params.c4 if hydraulics else 0.0]
    if s_dot.shape[-1] == 6:
        c += [params.c5, params.c6]
    elif s_dot.shape[-1] != 4 or params.c5 or params.c6:
        raise ValueError(f"s_dot must hold the rates of s1..s4, or of s1..s6 when c5 or c6 != 0; "
                         f"got {s_dot.shape[-1]} per row")
    return np.sum(s_dot ** 2 * np.array(c), axis=-1)


def state_problem(q, qd, params: ShearerParams, s=None) -> str | None:
    """Why a state is unusable, or None if it is finite and physically meaningful.

    Bounds (documented in docs/model.md): every value finite; |theta| < 45 deg;
    each rocker stays on its own side, |alpha_i + phi_i| <= 90 deg; walking units
    between 0.1 h and 10 h long, cylinders longer than 0.1 b_i (beyond that the
    spring-damper idealisation has bottomed out or torn off); speeds below
    100 m/s and 1000 rad/s. s: the deformations s1..s4 if already known (m).
    Plain Python on sequences: cheap enough to run after every FMU step.
    """
    names = COORDINATES + RATES
    values = list(q) + list(qd)
    for name, value in zip(names, values):
        if not math.isfinite(value):
            return f"state {name} = {value!r} is not finite"
    u, w, theta, phi1, phi2 = values[:5]
    if abs(theta) >= THETA_LIMIT:
        return f"body rotation theta = {theta:.6g} rad exceeds 45 deg"
    for i, (alpha, phi) in enumerate(((params.alpha1, phi1), (params.alpha2, phi2)), start=1):
        if abs(alpha + phi) > ROCKER_LIMIT:
            return f"rocker {i} angle alpha{i} + phi{i} = {alpha + phi:.6g} rad passes the vertical"
    if s is None:
        s = [0.0] * 4
        _kernel.state_lengths_into(values, params.as_tuple(), s)
    for j in (1, 2):
        length = params.h + s[j - 1]
        low, high = WALKING_RANGE[0] * params.h, WALKING_RANGE[1] * params.h
        if not low < length < high:
            return (f"walking unit {j} length {length:.6g} m (s{j} = {s[j - 1]:.6g} m) is "
                    f"outside (0.1 h, 10 h) = ({low:.6g}, {high:.6g}) m")
    for j, b in ((3, params.b1), (4, params.b2)):
        if b + s[j - 1] <= CYLINDER_MIN * b:
            return f"cylinder {j - 2} length {b + s[j - 1]:.6g} m is below 0.1 b{j - 2}"
    for name, value, limit in zip(names[5:], values[5:], RATE_LIMITS):
        if abs(value) >= limit:
            return f"state {name} = {value:.6g} exceeds {limit:g}"
    return None
