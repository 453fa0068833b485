"""Static equilibrium, linearisation and modes of the shearer model.

Everything here works on the state equations x' = (qd, qdd(q, qd, f)) that
`model.accelerations` evaluates (the generated kernel) and on their exact
partial derivatives (`shearer_core.jacobian`, generated from the same
derivation); no equation of motion is restated. Definitions, and the
finite-difference step of the cross-check, are in docs/analysis.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy import optimize

from shearer_core.dostep import ARM, N_INPUTS, N_LOADS
from shearer_core.jacobian import jacobians
from shearer_core.model import COORDINATES, accelerations, points, state_problem
from shearer_core.params import ShearerParams

N_Q = len(COORDINATES)
ZERO_FREQUENCY = 1e-2     # rad/s: slower than one cycle per 10 min, a mechanism over any run
RESIDUAL_TOL = 1e-9       # max |qdd| (m/s^2, rad/s^2) accepted as static equilibrium
SAME_POINT = 1e-6         # m or rad: two solutions closer than this are the same one
SINGULAR_RATIO = 1e-8     # smallest / largest singular value of d(qdd)/dq: not isolated
NO_ARM_TORQUE = (0.0, 0.0)   # tau_arm1, tau_arm2 (N m): the drives' reaction, absent unless given
UPRIGHT_TILT = math.radians(5.0)   # a walking unit tilted less than this from vertical stands upright
_CBRT_EPS = np.finfo(float).eps ** (1.0 / 3.0)


def state_derivative(x, f, params: ShearerParams, tau_arm=NO_ARM_TORQUE) -> np.ndarray:
    """x' of the 10-state first-order system, x = (u, w, theta, phi1, phi2, rates); tau_arm: the
    drives' reaction torques on the arms (N m)."""
    x = np.asarray(x, dtype=float)
    return np.concatenate([x[N_Q:], accelerations(x[:N_Q], x[N_Q:], f, params, tau_arm=tau_arm)])


def static_residual(q, f, params: ShearerParams, tau_arm=NO_ARM_TORQUE) -> np.ndarray:
    """qdd at rest (qd = 0): zero exactly at a static equilibrium under loads f (N) and arm
    torques tau_arm (N m)."""
    return accelerations(q, np.zeros(N_Q), f, params, tau_arm=tau_arm)


# --- static equilibrium ------------------------------------------------------------

@dataclass(frozen=True)
class EquilibriumReport:
    """Static equilibria under constant drum loads f = (f1..f4) N.

    solutions: the distinct converged, physically meaningful equilibria,
    stable ones first, then nearest rest; residuals: max |qdd| at each;
    isolated: False where the static Jacobian is singular (a continuum);
    stable: every mode of the linearisation decays or is a neutral mechanism;
    unique: exactly one solution and it is isolated;
    tilts: each solution's `walking_unit_tilts` (rad, from vertical).
    """

    f: tuple
    solutions: tuple
    residuals: tuple
    isolated: tuple
    stable: tuple
    unique: bool
    message: str
    tilts: tuple = ()

    @property
    def found(self) -> bool:
        return bool(self.solutions)

    @property
    def admissible(self) -> tuple:
        """Per solution: both walking units' body ends above their ground ends (|tilt| < 90 deg).
        A unit past the horizontal puts the machine below its own track: solvable, not a machine."""
        return tuple(bool(np.all(np.abs(t) < math.pi / 2)) for t in self.tilts)

    @property
    def upright(self) -> tuple:
        """Per solution: both walking units within `UPRIGHT_TILT` of vertical."""
        return tuple(bool(np.all(np.abs(t) < UPRIGHT_TILT)) for t in self.tilts)

    @property
    def q(self) -> np.ndarray:
        """The first solution: stable if any is, nearest rest (raises if none was found)."""
        if not self.solutions:
            raise ValueError(self.message)
        return self.solutions[0]


def swing_starts(params: ShearerParams, angles_deg=(0, -30, 30, -60, 60, -85, 85)) -> list:
    """Start points on the walking units' swing circle.

    Both walking units have free length h and stay parallel, so translating the
    body along (h sin psi, h (cos psi - 1)) leaves them undeformed: a
    mechanism. Equilibria under load lie near this circle at a tilt psi.
    """
    starts = []
    for psi in np.radians(angles_deg):
        q = np.zeros(N_Q)
        q[0], q[1] = params.h * math.sin(psi), params.h * (math.cos(psi) - 1.0)
        starts.append(q)
    return starts


def walking_unit_tilts(q, params: ShearerParams) -> np.ndarray:
    """Angles (rad) of walking units 1, 2 from the vertical, ground end to body end
    (positive: body end on the +x side); 0 at rest, +-pi when hanging straight down."""
    P = points(q, params)
    tilts = []
    for i in (1, 2):
        (xg, yg), (xt, yt) = P[f"walking{i}_ground"], P[f"walking{i}_top"]
        tilts.append(math.atan2(xt - xg, yt - yg))
    return np.array(tilts)


def _solve(f, params, start, tau_arm=NO_ARM_TORQUE):
    """Root of the static residual from one start; hybr first, Levenberg-Marquardt if it fails."""
    best = None
    for method in ("hybr", "lm"):
        sol = optimize.root(static_residual, start, args=(f, params, tau_arm), method=method, tol=1e-14)
        residual = float(np.max(np.abs(static_residual(sol.x, f, params, tau_arm))))
        if best is None or residual < best[1]:
            best = (sol.x, residual)
        if residual <= RESIDUAL_TOL:
            break
    return best


def is_isolated(lin: "Linearization") -> bool:
    """False if d(qdd)/dq (= -M^-1 K) is singular: a continuum of equilibria to first order."""
    sv = np.linalg.svd(lin.A[N_Q:, :N_Q], compute_uv=False)
    return bool(sv[-1] > SINGULAR_RATIO * sv[0])


def find_equilibria(params: ShearerParams, f, starts=None, tau_arm=NO_ARM_TORQUE) -> EquilibriumReport:
    """All static equilibria reachable from `starts` (default: `swing_starts`) under loads f (N)
    and arm torques tau_arm (N m; they enter the residual, the linearisations and the stability).

    A solution counts when max |qdd| <= RESIDUAL_TOL and `state_problem` finds
    the state meaningful. Not unique when several distinct solutions exist or
    the one found is not isolated.
    """
    f = tuple(float(v) for v in np.asarray(f, dtype=float).reshape(4))
    found, rejected = [], []
    for start in (swing_starts(params) if starts is None else starts):
        q, residual = _solve(f, params, np.asarray(start, dtype=float), tau_arm)
        if residual > RESIDUAL_TOL:
            continue
        problem = state_problem(q, np.zeros(N_Q), params)
        if problem:
            rejected.append(problem)
        elif all(np.max(np.abs(q - other[0])) > SAME_POINT for other in found):
            lin = linearize(params, q, f, tau_arm=tau_arm)
            stable = all(mode.stable for mode in modes(lin, params))
            found.append((q, residual, is_isolated(lin), stable))
    found.sort(key=lambda item: (not item[3], float(np.linalg.norm(item[0]))))
    solutions, residuals, isolated, stable = (tuple(column) for column in zip(*found)) \
        if found else ((), (), (), ())
    unique = len(solutions) == 1 and isolated[0]
    tilts = tuple(walking_unit_tilts(q, params) for q in solutions)
    report = EquilibriumReport(f, solutions, residuals, isolated, stable, unique, "", tilts)
    return replace(report, message=_describe(isolated, stable, rejected, report.admissible))


def _describe(isolated, stable, rejected, admissible) -> str:
    if not isolated:
        extra = f" ({len(rejected)} unphysical: {rejected[0]})" if rejected else ""
        return f"no static equilibrium found{extra}"
    if len(isolated) == 1 and isolated[0]:
        return "unique isolated equilibrium" + ("" if stable[0] else " (unstable)")
    parts = []
    if len(isolated) > 1:
        parts.append(f"{len(isolated)} distinct equilibria, {sum(stable)} stable")
    if not all(isolated):
        parts.append("singular static Jacobian (a continuum of equilibria: a mechanism)")
    if not all(admissible):
        parts.append(f"{sum(admissible)} admissible (the others have a walking unit past the horizontal)")
    return "not unique: " + "; ".join(parts)


# --- linearisation -----------------------------------------------------------------

@dataclass(frozen=True)
class Linearization:
    """x' ~ A (x - x_eq) about x_eq = (q_eq, qd_eq) under loads f.

    A: 10 x 10 (1/s, 1/s^2, mixed units), exact (step None, error 0.0: the
    generated derivatives, round-off only) or by central differences of step
    (10,), with error = max |A(step) - A(2 step)| / max |A|, an estimate
    (about 3x) of their truncation error.
    """

    A: np.ndarray
    x_eq: np.ndarray
    f: tuple
    step: np.ndarray | None
    error: float

    @property
    def stiffness(self) -> np.ndarray:
        """M^-1 K (1/s^2): minus the position block of the accelerations."""
        return -self.A[N_Q:, :N_Q]

    @property
    def damping(self) -> np.ndarray:
        """M^-1 C (1/s): minus the rate block of the accelerations."""
        return -self.A[N_Q:, N_Q:]


def default_step(x, params: ShearerParams) -> np.ndarray:
    """Central-difference steps cbrt(eps) * scale per state (see docs/analysis.md).

    Scale: the length h over which the walking units' sqrt() bends (m), the
    same at the body end, h / (L/2), for angles (rad); rates use the scale
    times 100 1/s (above the highest natural frequency, ~80 rad/s).
    """
    angle = params.h / (params.L / 2)
    scale = np.array([params.h, params.h, angle, angle, angle])
    scale = np.concatenate([scale, 100.0 * scale])
    return _CBRT_EPS * np.maximum(np.abs(np.asarray(x, dtype=float)), scale)


def _jacobian(x, f, params, step, tau_arm):
    A = np.empty((2 * N_Q, 2 * N_Q))
    for j in range(2 * N_Q):
        dx = np.zeros(2 * N_Q)
        dx[j] = step[j]
        A[:, j] = (state_derivative(x + dx, f, params, tau_arm)
                   - state_derivative(x - dx, f, params, tau_arm)) / (2 * step[j])
    return A


def _all_inputs(f, tau_arm) -> np.ndarray:
    """The doStep's INPUTS: the loads f, no hydraulic port, the arm torques."""
    inputs = np.zeros(N_INPUTS)
    inputs[:N_LOADS] = np.asarray(f, dtype=float).reshape(N_LOADS)
    inputs[ARM:] = np.asarray(tau_arm, dtype=float).reshape(N_INPUTS - ARM)
    return inputs


def linearize(params: ShearerParams, q_eq, f, qd_eq=None, step=None, tau_arm=NO_ARM_TORQUE) -> Linearization:
    """Jacobian of the state equations under loads f (N) and arm torques tau_arm (N m): exact
    (`shearer_core.jacobian`), or with a step (e.g. `default_step`) by central differences, the
    independent cross-check."""
    qd = np.zeros(N_Q) if qd_eq is None else np.asarray(qd_eq, dtype=float)
    x = np.concatenate([np.asarray(q_eq, dtype=float), qd])
    f = tuple(float(v) for v in np.asarray(f, dtype=float).reshape(4))
    if step is None:
        return Linearization(jacobians(x, _all_inputs(f, tau_arm), params)[1], x, f, None, 0.0)
    step = np.broadcast_to(np.asarray(step, float), x.shape)
    A = _jacobian(x, f, params, step, tau_arm)
    error = float(np.max(np.abs(A - _jacobian(x, f, params, 2 * step, tau_arm))) / np.max(np.abs(A)))
    return Linearization(A, x, f, np.array(step), error)


def input_matrix(params: ShearerParams, q_eq, f, qd_eq=None, tau_arm=NO_ARM_TORQUE, torques=False) -> np.ndarray:
    """d x' / d f (10 x 4; 1/(kg) and 1/(kg m) units), exact (`shearer_core.jacobian`), at loads f (N)
    and arm torques tau_arm (N m); torques: also d x' / d(tau_arm1, tau_arm2) (10 x 6, 1/(kg m^2))."""
    qd = np.zeros(N_Q) if qd_eq is None else np.asarray(qd_eq, dtype=float)
    x = np.concatenate([np.asarray(q_eq, dtype=float), qd])
    B = jacobians(x, _all_inputs(f, tau_arm), params)[2]
    return np.hstack([B[:, :N_LOADS], B[:, ARM:]]) if torques else B[:, :N_LOADS]


def harmonic_response(lin: Linearization, B, amplitude, phase, omega) -> np.ndarray:
    """Complex amplitudes X (10,) of the steady response to loads F_k sin(omega t + beta_k).

    Linear theory about lin's equilibrium: x(t) = x_eq + Im(X exp(i omega t)),
    (i omega I - A) X = B (F exp(i beta)); amplitude F (N), phase beta (rad),
    omega (rad/s). abs(X[j]) is the amplitude of state j.
    """
    load = np.asarray(amplitude, dtype=float) * np.exp(1j * np.asarray(phase, dtype=float))
    return np.linalg.solve(1j * omega * np.eye(2 * N_Q) - lin.A, B @ load)


# --- modes -------------------------------------------------------------------------

@dataclass(frozen=True)
class Mode:
    """One eigenvalue of the linearisation (the Im >= 0 member of a pair).

    eigenvalue lambda (1/s); shape: (u, w, theta, phi1, phi2) part of the
    eigenvector (m, rad per m), scaled so its largest `equivalent_displacement`
    is 1 m;
    kind: 'oscillatory', 'real' (non-oscillatory decay or growth) or 'zero'
    (|lambda| < ZERO_FREQUENCY: a mechanism); dominant: the coordinate with
    the largest equivalent displacement.
    """

    eigenvalue: complex
    shape: np.ndarray
    kind: str
    dominant: str

    @property
    def omega_n(self) -> float:
        """Natural frequency |lambda| (rad/s)."""
        return abs(self.eigenvalue)

    @property
    def frequency_hz(self) -> float:
        return self.omega_n / (2 * math.pi)

    @property
    def omega_d(self) -> float:
        """Damped frequency Im lambda (rad/s)."""
        return self.eigenvalue.imag

    @property
    def zeta(self) -> float:
        """Damping ratio -Re lambda / |lambda| (negative: the mode grows); nan for 'zero'."""
        return float("nan") if self.kind == "zero" else -self.eigenvalue.real / self.omega_n

    @property
    def stable(self) -> bool:
        """Decays (or is a neutral mechanism)."""
        return self.kind == "zero" or self.eigenvalue.real < 0


def levers(params: ShearerParams) -> np.ndarray:
    """Lengths (m) turning each coordinate into a displacement: 1, 1, L/2, L1, L2.

    theta * L/2 is the motion of the body's end, phi_i * L_i that of drum i
    about its hinge, so mode components in m and rad become comparable.
    """
    return np.array([1.0, 1.0, params.L / 2, params.L1, params.L2])


def equivalent_displacement(shape, params: ShearerParams) -> np.ndarray:
    """|shape| times `levers` (m per unit mode amplitude)."""
    return np.abs(np.asarray(shape)) * levers(params)


def modes(lin: Linearization, params: ShearerParams) -> list:
    """Eigen-analysis of A: one `Mode` per conjugate pair or real eigenvalue, slowest first
    (`eigenmodes` with the coordinates' `levers`)."""
    return eigenmodes(lin.A, np.arange(N_Q), levers(params), COORDINATES)


def eigenmodes(A, shape_rows, lever, names, paired=True) -> list:
    """One `Mode` per conjugate pair or real eigenvalue of A, slowest first.

    shape_rows: the rows of the eigenvectors that make the shape (the positions), lever:
    the length turning each into a displacement, names: theirs (the dominant one's).
    paired (a mechanical system, positions with their rates): near-zero eigenvalues come
    in pairs (a mechanism: position and velocity); round-off makes such a pair +-i eps or
    +-eps, and either way it is one mode. Unpaired (first order), each is one.
    """
    lever = np.asarray(lever, dtype=float)
    values, vectors = np.linalg.eig(A)
    result, zeros = [], 0
    for value, vector in zip(values, vectors.T):
        if value.imag < 0:
            continue
        if paired and abs(value) < ZERO_FREQUENCY and value.imag == 0:
            zeros += 1
            if zeros % 2 == 0:   # the second real member of a zero pair
                continue
        shape = vector[shape_rows]
        size = np.abs(shape) * lever
        big = int(np.argmax(size))
        # Largest equivalent displacement becomes exactly +1 m (and real).
        shape = shape / (shape[big] * lever[big])
        if abs(value) < ZERO_FREQUENCY:
            kind = "zero"
        elif value.imag > 0:
            kind = "oscillatory"
        else:
            kind = "real"
        result.append(Mode(complex(value), shape, kind, names[big]))
    return sorted(result, key=lambda mode: mode.omega_n)


def walking_mode_vs_load(params: ShearerParams, f, scales) -> list:
    """(scale, equilibrium report, slowest mode) under loads scale * f (N).

    The slowest mode is the walking units' swing: a zero pair without load.
    The mode is None where no equilibrium was found.
    """
    rows = []
    for scale in scales:
        load = scale * np.asarray(f, dtype=float)
        report = find_equilibria(params, load)
        mode = modes(linearize(params, report.q, load), params)[0] if report.found else None
        rows.append((float(scale), report, mode))
    return rows


def pendulum_frequency(params: ShearerParams, f) -> float:
    """Swing frequency (rad/s) of a rigid machine hanging on the walking units under loads f.

    Independent estimate, not from the kernel: the two parallel units of length
    h form a parallelogram, so the whole mass M + m1 + m2 swings as a pendulum
    of length h in the field of the resultant load, omega^2 = |F| / ((M + m1 + m2) h).
    It neglects the rockers' flexibility and the units' stretch; exact as the load -> 0.
    """
    f = np.asarray(f, dtype=float)
    resultant = math.hypot(f[0] + f[2], f[1] + f[3])
    return math.sqrt(resultant / ((params.M + params.m1 + params.m2) * params.h))
