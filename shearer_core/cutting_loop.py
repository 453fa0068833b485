"""The closed cutting loop, monolithic (cutting spec; docs/cutting.md): the shearer's RK4 with the
drums' loads from their picks (shearer_core.cutting_picks) at every stage, from that stage's drum
displacements d(t) and the delayed d(t - T) of the run's own history.

The delayed displacement is the cubic Hermite interpolant of the stored steps' drum displacements
and velocities (the kernel's drum{i}_x/_y and drum{i}_vx/_vy): O(dt^4), as accurate as RK4, and
d(s) = d(t_0) for s <= t_0 (the spec: cutting steadily at rest before the start). dt < T is
required, so that every stage's t - T falls on a step already taken.

Every step's state is held to the doStep's check by simulate's own driver (simulation.run_checked):
a diverging run stops with the same SimulationError, its .partial a CuttingResult.

The drives' reaction torques tau_arm1, tau_arm2 (the picks' outputs, cutting-spec "Reaction on the
machine") act on the arms at every stage, through the kernel's port (derivation.rhs_arm), with that
stage's loads.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import _kernel
from . import backend as backends
from .cutting import PICK_OUTPUTS, PickLoads
from .cutting_picks import cutting_loads_into
from .integrator import N_STATES
from .model import OBSERVABLES, observables, port_vector
from .params import ShearerParams
from .simulation import (SimulationResult, check_every, checked_start, likely_cause, run_checked, stage_times,
                         stopped)

_DRUM = OBSERVABLES.index("drum1_x")          # drum1_x, drum1_y, drum2_x, drum2_y, then their rates
assert OBSERVABLES[_DRUM:_DRUM + 8] == ("drum1_x", "drum1_y", "drum2_x", "drum2_y",
                                        "drum1_vx", "drum1_vy", "drum2_vx", "drum2_vy")
TORQUE_COLUMNS = PICK_OUTPUTS[4:]              # M_drum1, M_drum2, tau_arm1, tau_arm2
_TAU, _PORT_TAU = PICK_OUTPUTS.index("tau_arm1"), _kernel.PORT.index("tau_arm1")   # then tau_arm2 in each
CLOSED_LOOP_CHECK = ("check the picks (a coal past the machine's regenerative stability boundary makes its vibration "
                     "grow: docs/cutting.md), the parameters and x0")


class DrumHistory:
    """The drums' displacements d and velocities v (4 each) at the steps t_0 + k dt, and the cubic
    Hermite interpolant between them; held at d(t_0) before t_0."""

    def __init__(self, t0: float, dt: float, n_steps: int):
        self.t0, self.dt = t0, dt
        self.d = np.zeros((n_steps + 1, 4))
        self.v = np.zeros((n_steps + 1, 4))
        self.count = 0

    def append(self, d, v) -> None:
        self.d[self.count], self.v[self.count] = d, v
        self.count += 1

    def at(self, s: float, out: list) -> None:
        """d(s) into out (4 floats), s at or before the last stored step."""
        tau = (s - self.t0) / self.dt
        if tau <= 0.0:
            out[:] = self.d[0].tolist()
            return
        k = min(int(tau), self.count - 2)
        if k < 0 or tau > self.count - 1:
            raise ValueError(f"the delayed time {s!r} s is past the stored history")
        x = tau - k                                 # in [0, 1] across [t_k, t_k+1]
        h00, h10 = (1 + 2 * x) * (1 - x) ** 2, x * (1 - x) ** 2
        h01, h11 = x * x * (3 - 2 * x), x * x * (x - 1)
        d0, d1, v0, v1 = self.d[k], self.d[k + 1], self.v[k], self.v[k + 1]
        out[:] = (h00 * d0 + h10 * self.dt * v0 + h01 * d1 + h11 * self.dt * v1).tolist()


@dataclass
class _Stage:
    """Scratch of one closed-loop run (plain lists, as the kernel's Python path wants)."""

    observed: list
    d: list
    delayed: list
    picks: list
    acc: list


def _drums(x, p, stage: _Stage) -> None:
    """The drums' displacements (stage.d) and velocities (stage.observed[_DRUM + 4:]) at state x."""
    _kernel.observables_into(x, p, stage.observed)
    stage.d[:] = stage.observed[_DRUM:_DRUM + 4]


def _loads(t, picks_args, history, period, stage: _Stage) -> bool:
    """The pick outputs at t into stage.picks, from stage.d and d(t - T) from the history; False (and
    NaN outputs, which make the step's state NaN for the check to refuse) when a displacement is not finite."""
    history.at(t - period, stage.delayed)
    if cutting_loads_into(t, stage.d, stage.delayed, *picks_args, stage.picks):
        stage.picks[:] = [math.nan] * len(stage.picks)
        return False
    return True


def check_step(picks: PickLoads, dt) -> None:
    """ValueError unless dt (s) < T: every stage's t - T must fall on a step already taken."""
    if not dt < picks.pass_period:
        raise ValueError(f"dt = {dt!r} s must be below the pass period T = 2 pi / (drum_speed vanes) = "
                         f"{picks.pass_period!r} s (the delayed displacement would fall inside the step)")


def simulate_cutting(params: ShearerParams, picks: PickLoads, t_end, dt, *, x0=None, every=1, F_cyl=(0.0, 0.0),
                     arm_torques=True):
    """The closed loop from x0 (rest by default) to t_end with RK4 steps dt (s, dt < T); see the module.
    arm_torques: False leaves the drives' reaction out of the machine (the loop before it acted,
    for comparison); the result's torques are the picks' either way.
    Returns a CuttingResult: loads f1..f4 and the torques at the kept steps. Every step's state is held to
    the doStep's check as simulation.simulate's are (simulation.run_checked): the first refused stops the
    run with a SimulationError whose .partial is the CuttingResult of the rows before it."""
    if not isinstance(picks, PickLoads):
        raise TypeError("picks must be a PickLoads")
    check_every(every)
    n_steps, _ = stage_times(t_end, dt)
    check_step(picks, dt)
    period = picks.pass_period
    p, port, picks_args = params.as_tuple(), port_vector(F_cyl), picks.kernel_arguments()
    start = checked_start(x0, params)
    x = list(start)
    stage = _Stage([0.0] * len(OBSERVABLES), [0.0] * 4, [0.0] * 4, [0.0] * len(PICK_OUTPUTS), [0.0] * 5)
    history = DrumHistory(0.0, float(dt), n_steps)
    k = [[0.0] * 10 for _ in range(4)]

    def observe(n) -> bool:
        """The drums at step n's state x into the history, and the picks at (t_n, x)."""
        _drums(x, p, stage)
        history.append(stage.d, stage.observed[_DRUM + 4:_DRUM + 8])
        return _loads(n * dt, picks_args, history, period, stage)

    def advance(done, m, chunk, outputs):
        chunk[0][:], outputs[0] = x, stage.picks        # step done: its picks are already in stage
        for j in range(1, m + 1):
            _rk4_step((done + j - 1) * dt, x, dt, picks_args, p, port, history, period, stage, k, arm_torques)
            finite = observe(done + j)
            chunk[j][:], outputs[j] = x, stage.picks
            if not finite:
                return j       # no history to go on from: the check refuses this state
        return m

    observe(0)
    run = run_checked(backends.get("python"), p, start, n_steps, every, advance, len(PICK_OUTPUTS))
    kept = run.states.shape[0]
    result = CuttingResult(t=np.arange(kept) * (every * dt), q=run.states[:, :5], qd=run.states[:, 5:],
                           loads=run.outputs[:, :4], params=params, backend="python",
                           torques=run.outputs[:, 4:], picks=picks)
    if run.refused is not None:
        raise stopped(result, dt, run, likely_cause(closed_loop_fastest_mode(params, picks, start, arm_torques), dt,
                                                    "the fastest mode of the machine with its picks' stiffness",
                                                    CLOSED_LOOP_CHECK))
    return result


def closed_loop_fastest_mode(params: ShearerParams, picks: PickLoads, x, arm_torques=True) -> float:
    """The largest |eigenvalue| (1/s) of the closed loop linearized at state x and t = 0, the delayed
    displacement held: the shearer's exact Jacobian (jacobian.jacobians, at the picks' loads and, with
    arm_torques, their arm torques) with the loads' and the torques' dependence on the drums,
    d(f, tau_arm)/dd by central differences of the picks (1 um), through the drums' exact dd/dx."""
    from .dostep import ARM, N_INPUTS, N_LOADS
    from .jacobian import jacobians   # the slow path of a failed run only

    values = observables(x[:5], x[5:], params)
    d = [values[name] for name in OBSERVABLES[_DRUM:_DRUM + 4]]
    rows = list(range(N_LOADS)) + ([_TAU, _TAU + 1] if arm_torques else [])   # the outputs that act
    columns = list(range(N_LOADS)) + ([ARM, ARM + 1] if arm_torques else [])  # the inputs they drive
    inputs = np.zeros(N_INPUTS)
    inputs[columns] = picks.evaluate(0.0, d, d)[rows]
    _, A, B, C, _ = jacobians(x, inputs, params)
    step, gain = 1e-6, np.zeros((len(rows), 4))
    for j in range(4):
        plus, minus = list(d), list(d)
        plus[j] += step
        minus[j] -= step
        gain[:, j] = (picks.evaluate(0.0, plus, d) - picks.evaluate(0.0, minus, d))[rows] / (2 * step)
    dd_dx = C[N_STATES + _DRUM:N_STATES + _DRUM + 4]
    closed = A + B[:, columns] @ gain @ dd_dx
    return float(np.max(np.abs(np.linalg.eigvals(closed))))


def _result(params, picks, states, outputs, interval) -> "CuttingResult":
    return CuttingResult(t=np.arange(states.shape[0]) * interval, q=states[:, :5], qd=states[:, 5:],
                         loads=outputs[:, :4], params=params, backend="python", torques=outputs[:, 4:], picks=picks)


def _rk4_step(t, x, dt, picks_args, p, port, history, period, stage, k, arm_torques) -> None:
    """One RK4 step of x (in place), the picks evaluated at each stage's time and state. The stage
    loads depend on the stage state, so integrator.rk4_step (loads given in advance) cannot serve."""
    x_stage = list(x)
    for j in range(4):
        c = 0.0 if j == 0 else (dt if j == 3 else 0.5 * dt)
        if j:
            x_stage = [x[i] + c * k[j - 1][i] for i in range(10)]
            _drums(x_stage, p, stage)
            _loads(t + c, picks_args, history, period, stage)
        # j == 0: stage.picks already holds the loads at (t, x)
        if arm_torques:   # the drives' reaction on the arms, with this stage's loads
            port[_PORT_TAU], port[_PORT_TAU + 1] = stage.picks[_TAU], stage.picks[_TAU + 1]
        _kernel.accelerations_into(x_stage, stage.picks[0:4], port, p, stage.acc)
        k[j][0:5], k[j][5:10] = x_stage[5:10], stage.acc
    for i in range(10):
        x[i] = x[i] + dt / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i])


@dataclass
class CuttingResult(SimulationResult):
    """A SimulationResult of the closed loop, plus the torques (N x 4: M_drum1, M_drum2, tau_arm1,
    tau_arm2, N m) at the kept steps and the PickLoads that made them."""

    torques: np.ndarray = None
    picks: PickLoads = None

    def columns(self) -> dict:
        cols = super().columns()
        cols.update(zip(TORQUE_COLUMNS, self.torques.T))
        return cols
