"""The boundary of self-excited (regenerative) cutting vibration (issue 28 item 6; docs/cutting.md,
"Stability of the cut"), in cutting_resistance A against the drum speed Omega.

The linear delayed system about the loaded static equilibrium x_eq (the machine cutting steadily):

    x'(t) = A x(t) + B H (d(t) - d(t - T)),    d = C x,    T = 2 pi / (Omega m)

A (10 x 10) and B (10 x 6, by the drum loads f1..f4 and the arm torques tau_arm1, tau_arm2) are the
exact Jacobians of the state equations (`shearer_core.jacobian`, through `analysis.linearize` and
`analysis.input_matrix`) at the loaded equilibrium, its mean loads and mean arm torques included;
C (4 x 10) the exact derivative of the drums' displacements (drum1_x, drum1_y, drum2_x, drum2_y) by
the state; T the cutting spec's pass period (`PickLoads.pass_period`). H (6 x 4: N/m for the loads,
N m/m for the torques), the pick model's gain: the derivative d(f, tau_arm)/d(d - d_delayed) of the
pick model itself (`PickLoads.evaluate`, shearer_core's one source) by central differences in
d_delayed, at PASS_SAMPLES times over the picks' pattern period (`cutting_speeds.pattern_period`:
the loads and the gain repeat with it). Regenerative, it enters as d tau/d d = -d tau/d d_delayed
(and so for f): the torque tau_i = -sigma_i r_i sum F_c answers the chip as the loads do, and
enters the generalized forces as Q_theta = tau1 + tau2, Q_phi1 = -tau1, Q_phi2 = tau2 through B's
tau columns (the derivation's, shearer_codegen). The linear law's force is linear in the chip
thickness, so each difference is exact but for a pick that starts or stops cutting inside the step.
`directional_matrix` averages them (the zeroth-order, averaged directional coefficients of
milling); with the linear law H = A H_1, H_1 independent of A.

arm_torques=False everywhere drops the torques (B's tau columns and the equilibrium's mean
torques): the loop of `simulate_cutting(..., arm_torques=False)`, and the spec's recorded prototype.

The critical A is `delay_boundary.first_crossing` (D-subdivision) of the averaged system, with the
loaded equilibrium taken at the critical A itself (the loads scale with it) by a fixed point.
`periodic_radius` is the check: the semi-discretization of the time-periodic system (H(t) per
step, not averaged).

Left out, and why (docs/cutting.md): the part of d(f, tau)/dd(t) that is not regenerative (a pick
crossing the trailing drum's cap or the seam's edge as the drum moves: an instantaneous stiffness).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from shearer_core.cutting import DRUM_INPUTS as DRUMS, PICK_OUTPUTS, PickLoads
from shearer_core.dostep import N_STATES, OBSERVABLES
from shearer_core.jacobian import jacobians
from shearer_core.params import ShearerParams

from . import delay_boundary
from .analysis import N_Q, find_equilibria, input_matrix, linearize, modes
from .cutting_speeds import machine_picks, pass_loads, pattern_period

PARAM = "cutting_resistance"
PASS_SAMPLES = 97           # times per pattern period for the averages (T / 12 with 36 evenly spread picks:
                            # the picks' sampled angles 10 deg / 97 apart)
DISPLACEMENT_STEP = 1e-7    # m: the central difference in d_delayed (the chip is ~ 4 cm at the defaults)
OMEGA_STEP = 0.02           # rad/s: the D-subdivision grid (a 0.8 % mode at 27 rad/s is 0.44 rad/s wide)
OMEGA_MAX_FACTOR = 2.5      # the grid reaches 2.5x the fastest mode
FIXED_POINT_TOL = 1e-10     # relative change of the mean loads that ends the equilibrium's fixed point
CRITICAL_TOL = 1e-7         # relative change of the critical value that ends its fixed point
FIXED_POINT_ITERATIONS = 20
# The averaged loads jump as a sampled pick crosses the trailing drum's cap (a quadrature of a
# discontinuous integrand), so a fixed point can end in a 2-cycle: accepted if its change is below
JUMP_TOL = 2e-3             # of the largest mean load, or of the critical value
SD_STEPS = 144              # semi-discretization steps per T (4.6 ms at T = 2/3 s: 40 per 27 rad/s cycle)
_DRUM_ROWS = [N_STATES + OBSERVABLES.index(name) for name in DRUMS]
GAIN_OUTPUTS = ("f1", "f2", "f3", "f4", "tau_arm1", "tau_arm2")   # H's rows, B's columns
_GAIN_ROWS = [PICK_OUTPUTS.index(name) for name in GAIN_OUTPUTS]


@dataclass(frozen=True)
class StabilityPoint:
    """The boundary at one drum speed: critical (N/m), the smallest cutting_resistance at which the
    cut vibrates itself; chatter_frequency (rad/s), the frequency of the root that crosses; drum_speed
    (rad/s); period T (s); q_eq, the loaded equilibrium at the critical value."""

    param: str
    critical: float
    chatter_frequency: float
    drum_speed: float
    period: float
    q_eq: np.ndarray
    arm_torques: bool = True

    def as_dict(self) -> dict:
        return {"param": self.param, "critical": float(self.critical),
                "chatter_frequency": float(self.chatter_frequency), "drum_speed": float(self.drum_speed),
                "period": float(self.period), "q_eq": [float(v) for v in self.q_eq],
                "arm_torques": bool(self.arm_torques)}


@dataclass(frozen=True)
class DelaySystem:
    """The linear delayed system of one PickLoads at its loaded equilibrium (q_eq, f, tau): A, B
    (10 x 6, the tau columns 0 without arm_torques), C and the averaged gain per unit
    cutting_resistance H1 (6 x 4: by GAIN_OUTPUTS, per N/m of A), T (s)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    H1: np.ndarray
    period: float
    q_eq: np.ndarray
    f: np.ndarray
    tau: np.ndarray
    arm_torques: bool

    @property
    def regenerative_input(self) -> np.ndarray:
        """B H1 (10 x 4): x' = A x + A_cut B H1 (d - d_delayed)."""
        return self.B @ self.H1


def drum_displacement_matrix(params: ShearerParams, x) -> np.ndarray:
    """C (4 x 10): d(drum1_x, drum1_y, drum2_x, drum2_y) / dx, exact (`shearer_core.jacobian`)."""
    return jacobians(x, np.zeros(4), params)[3][_DRUM_ROWS]


def drum_displacements(params: ShearerParams, q) -> np.ndarray:
    """The drums' displacements from rest (m) at positions q, from the kernel's observables."""
    from shearer_core.model import observables
    values = observables(np.asarray(q, float), np.zeros(N_Q), params)
    return np.array([values[name] for name in DRUMS])


def pass_times(picks: PickLoads, samples) -> np.ndarray:
    """`samples` times (s) at the middles of equal parts of one pass period T (the semi-discretization's
    steps)."""
    return (np.arange(samples) + 0.5) * (picks.pass_period / samples)


def mean_loads(picks: PickLoads, d, samples=PASS_SAMPLES) -> np.ndarray:
    """The picks' f1..f4 (N) and tau_arm1, tau_arm2 (N m) (GAIN_OUTPUTS) averaged over one pass with
    the drums held at d (no regeneration): `cutting_speeds.pass_loads`' samples over the picks'
    pattern period."""
    return pass_loads(picks, d, samples)[:, _GAIN_ROWS].mean(axis=0)


def gain_at(picks: PickLoads, d, t, step=DISPLACEMENT_STEP, args=None) -> np.ndarray:
    """H(t) (6 x 4: N/m, N m/m): d(f1..f4, tau_arm1, tau_arm2)/d(d - d_delayed) of the pick model at
    time t, drums at d, by central differences of step (m) in d_delayed."""
    args = picks.kernel_arguments() if args is None else args
    d = np.asarray(d, dtype=float)
    H = np.zeros((len(GAIN_OUTPUTS), 4))
    for j in range(4):
        delta = np.zeros(4)
        delta[j] = step
        # d - d_delayed = +step and -step
        H[:, j] = (picks.evaluate(t, d, d - delta, args) - picks.evaluate(t, d, d + delta, args))[_GAIN_ROWS] \
            / (2 * step)
    return H


def directional_matrix(picks: PickLoads, d, samples=PASS_SAMPLES) -> np.ndarray:
    """H (6 x 4, N/m and N m/m): `gain_at` averaged over one pass, at the times `mean_loads` samples
    (the gain repeats with the picks' pattern period, as the loads do)."""
    args, period = picks.kernel_arguments(), pattern_period(picks)
    return np.mean([gain_at(picks, d, period * j / samples, args=args) for j in range(samples)], axis=0)


def loaded_equilibrium(params: ShearerParams, picks: PickLoads, q_start=None, arm_torques=True,
                       samples=PASS_SAMPLES):
    """(q_eq, f, tau) with f (N) and tau = (tau_arm1, tau_arm2) (N m; 0 without arm_torques) the picks'
    pass-mean loads and arm torques at q_eq's drum displacements (`samples` per pattern period), the
    machine's static equilibrium under both: a fixed point (the trailing drum's cut depends on its
    height). Raises if no equilibrium is found or it does not settle."""
    def mean(q):
        values = mean_loads(picks, drum_displacements(params, q), samples)
        return values[:4], (values[4:] if arm_torques else np.zeros(2))

    q = np.zeros(N_Q) if q_start is None else np.asarray(q_start, float)
    f, tau = mean(q)
    change = math.inf
    for _ in range(FIXED_POINT_ITERATIONS):
        report = find_equilibria(params, f, starts=None if q_start is None and not np.any(q) else [q], tau_arm=tau)
        if not report.found:
            raise ValueError(f"no loaded equilibrium under the mean pick loads {f.tolist()} N and arm torques "
                             f"{tau.tolist()} N m: {report.message}")
        q = report.q
        f_new, tau_new = mean(q)
        # the torques are r sum F_c: their change is that of the loads, in N m
        change = max(np.max(np.abs(f_new - f)) / max(1.0, np.max(np.abs(f))),
                     np.max(np.abs(tau_new - tau)) / max(1.0, np.max(np.abs(tau))))
        f, tau = f_new, tau_new
        if change <= FIXED_POINT_TOL:
            return q, f, tau
    if change <= JUMP_TOL:
        return q, f, tau
    raise ValueError(f"the loaded equilibrium did not settle in {FIXED_POINT_ITERATIONS} iterations "
                     f"(the mean loads still change by {change:.3g} of the largest)")


def delay_system(params: ShearerParams, picks: PickLoads, q_start=None, arm_torques=True) -> DelaySystem:
    """The linear delayed system at picks' loaded equilibrium (see the module; arm_torques: the drives'
    reaction in it); raises if that equilibrium is not stable without the regeneration (D-subdivision
    starts from a stable system)."""
    if picks.pick_law != "linear" or not picks.cutting_resistance > 0:
        raise ValueError(f"parameter pick_law = {picks.pick_law!r}, cutting_resistance = "
                         f"{picks.cutting_resistance!r}: the boundary in cutting_resistance needs the linear "
                         "law and A > 0")
    q, f, tau = loaded_equilibrium(params, picks, q_start, arm_torques)
    lin = linearize(params, q, f, tau_arm=tau)
    unstable = [m for m in modes(lin, params) if not m.stable]
    if unstable:
        raise ValueError(f"the loaded equilibrium is unstable without regeneration (a {unstable[0].dominant} "
                         f"mode at {unstable[0].eigenvalue:.4g} 1/s)")
    H1 = directional_matrix(picks, drum_displacements(params, q)) / picks.cutting_resistance
    B = input_matrix(params, q, f, tau_arm=tau, torques=True)
    if not arm_torques:
        B[:, 4:] = 0.0
    return DelaySystem(lin.A, B, drum_displacement_matrix(params, lin.x_eq), H1, picks.pass_period, q, f, tau,
                       arm_torques)


_EYE = np.eye(len(DRUMS))


def _crossing(system: DelaySystem) -> tuple:
    omega_max = OMEGA_MAX_FACTOR * float(np.max(np.abs(np.linalg.eigvals(system.A))))
    return delay_boundary.first_crossing(system.A, system.regenerative_input, system.C, _EYE, -_EYE,
                                         system.period, omega_max, OMEGA_STEP)


def critical_value(params: ShearerParams, picks: PickLoads, drum_speed=None, start=None,
                   arm_torques=True) -> StabilityPoint:
    """The critical cutting_resistance (N/m) at drum_speed (rad/s; default the picks'): see the module
    (arm_torques: the drives' reaction in the loop). The fixed point starts from picks' own
    cutting_resistance, or from `start` (a StabilityPoint: its critical value and equilibrium, e.g. the
    chart's previous speed)."""
    if drum_speed is not None:
        picks = picks.replace(drum_speed=float(drum_speed))
    value, q, change = picks.cutting_resistance, None, math.inf
    if start is not None and math.isfinite(start.critical):
        value, q = start.critical, start.q_eq
    for _ in range(FIXED_POINT_ITERATIONS):
        system = delay_system(params, picks.replace(cutting_resistance=value), q, arm_torques)
        q = system.q_eq
        new, omega = _crossing(system)
        if not math.isfinite(new):
            return StabilityPoint(PARAM, math.inf, math.nan, picks.drum_speed, picks.pass_period, q, arm_torques)
        change, value = abs(new - value) / new, new
        if change <= CRITICAL_TOL:
            break
    if change > JUMP_TOL:
        raise ValueError(f"the critical {PARAM} did not settle in {FIXED_POINT_ITERATIONS} iterations "
                         f"(it still changes by {change:.3g})")
    return StabilityPoint(PARAM, value, omega, picks.drum_speed, picks.pass_period, q, arm_torques)


def periodic_radius(params: ShearerParams, picks: PickLoads, steps=SD_STEPS, arm_torques=True) -> float:
    """The semi-discretization's largest |multiplier| (< 1: stable) of the time-periodic system at
    picks' own cutting_resistance: H(t) of the pick model at each of `steps` steps over T (not
    averaged), A, B, C at picks' loaded equilibrium."""
    system = delay_system(params, picks, arm_torques=arm_torques)
    d, args = drum_displacements(params, system.q_eq), picks.kernel_arguments()
    BH = [system.B @ gain_at(picks, d, t, args=args) for t in pass_times(picks, steps)]
    return delay_boundary.spectral_radius(system.A, BH, system.C, _EYE, -_EYE, 1.0, system.period, steps)


def linear_growth_rate(params: ShearerParams, picks: PickLoads, steps=SD_STEPS, arm_torques=True) -> float:
    """sigma (1/s): the largest Re lambda of the averaged system at picks' own cutting_resistance, from
    the semi-discretization's largest multiplier mu: ln|mu| / T (> 0: the vibration grows)."""
    system = delay_system(params, picks, arm_torques=arm_torques)
    radius = delay_boundary.spectral_radius(system.A, system.regenerative_input, system.C, _EYE, -_EYE,
                                            picks.cutting_resistance, system.period, steps)
    return math.log(radius) / system.period


def stability_chart(params: ShearerParams, picks: PickLoads, drum_speeds, arm_torques=True) -> list:
    """critical_value at each drum speed (rad/s), each started from the one before: the chart's boundary."""
    points = []
    for w in drum_speeds:
        points.append(critical_value(params, picks, drum_speed=w, start=points[-1] if points else None,
                                     arm_torques=arm_torques))
    return points


def verdict(params: ShearerParams, picks: PickLoads, arm_torques=True) -> dict:
    """The boundary at picks' drum speed, and where picks' own cutting_resistance sits against it:
    ratio = operating / critical (> 1: past the boundary, the cut vibrates itself)."""
    point = critical_value(params, picks, arm_torques=arm_torques)
    operating = picks.cutting_resistance
    return {**point.as_dict(), "operating": operating, "ratio": float(operating / point.critical),
            "stable": bool(operating < point.critical),
            "method": "D-subdivision of the pass-averaged linearization (docs/cutting.md)"}


def picks_for(preset: str, params: ShearerParams, **changes) -> PickLoads:
    """The PickLoads a preset cuts with: the drums' rest positions from params, the machine preset's
    MACHINE_DRUM, then changes (PickLoads fields; a float given for an integer field is checked by
    PickLoads as a whole number)."""
    picks = machine_picks(params) if preset == "machine" else PickLoads.for_machine(params)
    return picks.replace(**changes) if changes else picks      # replace names an unknown field


def verdict_text(result: dict) -> str:
    """`verdict`'s result in one sentence."""
    side = "below it: the cut is stable" if result["stable"] else "past it: the cut vibrates itself"
    return (f"critical {result['param']} = {result['critical']:.5g} N/m at drum_speed = {result['drum_speed']:.6g} "
            f"rad/s (T = {result['period']:.4g} s; chatter at {result['chatter_frequency']:.4g} rad/s); the "
            f"operating {result['operating']:.5g} N/m is {result['ratio']:.3g} times it, {side}")
