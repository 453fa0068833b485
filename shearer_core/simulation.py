"""`simulate`: run the model with RK4 and return named results.

Results use the FMU's variable names (`u`, `phi1_dot`, `s3`, `F_hyd1`, ...) and
convert to the numpy structured array that fmpy returns (`to_structured()`),
so a script can switch between the core and the FMU without other changes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import backend as backends
from .loads import LOAD_COLUMNS
from .model import COORDINATES, ELEMENT_FORCES, OBSERVABLES, RATES, port_vector, state_problem
from .params import ShearerParams


@dataclass
class SimulationResult:
    """Trajectory of one run; arrays have one row per output time.

    t (s); q, qd (N x 5: u, w, theta, phi1, phi2 in m, rad and rates);
    loads (N x 4, N); observables: name -> (N,) for every model OBSERVABLE.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    loads: np.ndarray
    params: ShearerParams
    backend: str | None = field(default=None, repr=False)
    _observables: dict | None = field(default=None, repr=False)

    @property
    def observables(self) -> dict:
        """name -> (N,) for every model OBSERVABLE, computed from q, qd on first use
        (a caller that reads only q and qd, e.g. a sweep, never pays for them)."""
        if self._observables is None:
            self._observables = observe(np.hstack([self.q, self.qd]), self.params, self.backend)
        return self._observables

    @property
    def s(self) -> np.ndarray:
        """Element deformations s1..s4 (N x 4, m)."""
        return np.column_stack([self.observables[f"s{j}"] for j in range(1, 5)])

    @property
    def s_dot(self) -> np.ndarray:
        return np.column_stack([self.observables[f"s{j}_dot"] for j in range(1, 5)])

    @property
    def element_forces(self) -> np.ndarray:
        """Element forces k s + c ds/dt in ELEMENT_FORCES order (N x 6, N): walking units,
        cylinders (tension positive), traction element (pulling A_i back: positive for s5 > 0)."""
        return np.column_stack([self.observables[name] for name in ELEMENT_FORCES])

    @property
    def drum_positions(self) -> np.ndarray:
        """Drum displacements from rest, (x1, y1, x2, y2) (N x 4, m)."""
        return np.column_stack([self.observables[n] for n in
                                ("drum1_x", "drum1_y", "drum2_x", "drum2_y")])

    @property
    def energies(self) -> tuple:
        """(T, U) arrays in J."""
        return self.observables["E_kin"], self.observables["E_pot"]

    def columns(self) -> dict:
        """Every output by name, in the FMU's order, time first."""
        cols = {"time": self.t}
        cols.update(zip(COORDINATES, self.q.T))
        cols.update(zip(RATES, self.qd.T))
        cols.update(self.observables)
        cols.update(zip(LOAD_COLUMNS, self.loads.T))
        return cols

    def __getitem__(self, name) -> np.ndarray:
        return self.columns()[name]

    def to_structured(self) -> np.ndarray:
        """A numpy structured array like `fmpy.simulate_fmu` returns."""
        cols = self.columns()
        out = np.empty(self.t.size, dtype=[(name, float) for name in cols])
        for name, values in cols.items():
            out[name] = values
        return out

    def to_csv(self, path) -> None:
        """Write all columns to CSV, units in the header (result_csv: `shearer run`'s format)."""
        from .result_csv import write_columns   # imports the interface, which imports this module's kin
        write_columns(path, self.columns())


def initial_state(x0=None) -> list:
    """x0 as 10 floats (q then qd); None means rest."""
    if x0 is None:
        return [0.0] * 10
    x = np.asarray(x0, dtype=float).reshape(-1)
    if x.size != 10:
        raise ValueError(f"x0 must have 10 values (q then qd), got {x.size}")
    for name, value in zip(COORDINATES + RATES, x):
        if not math.isfinite(value):
            raise ValueError(f"x0: {name} = {value!r} is not finite")
    return x.tolist()


def stage_times(t_end, dt):
    """Number of steps and the 2n+1 RK4 stage times t0, t0 + dt/2, t1, ..."""
    for name, value in (("t_end", t_end), ("dt", dt)):
        if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    n_steps = round(t_end / dt)
    if n_steps < 1 or abs(n_steps * dt - t_end) > 1e-9 * t_end:
        raise ValueError(f"t_end = {t_end!r} s must be a whole number of steps dt = {dt!r} s")
    return n_steps, np.arange(2 * n_steps + 1) * (dt / 2)


def sample_loads(loads, times) -> np.ndarray:
    """loads(times) as a (len(times), 4) array; falls back to one call per time."""
    try:
        table = np.asarray(loads(times), dtype=float)
    except TypeError:   # a scalar-only callable, e.g. one using math.sin
        table = None
    if table is None or table.shape != (times.size, 4):
        table = np.array([np.asarray(loads(t), dtype=float).reshape(4) for t in times])
    bad = ~np.isfinite(table)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise ValueError(f"load f{col + 1} at t = {times[row]!r} s is {table[row, col]!r}")
    return table


class SimulationError(ValueError):
    """simulate stopped at a state that is not finite or past the model's bounds (the doStep's
    check, model.state_problem). partial: the SimulationResult up to the last state that passed
    (nothing computed is lost); time: when the refused state was reached (s); problem: what
    state_problem says of it (names the coordinate); summary: the message without its last
    clause, which says where the rows are (error.partial; a caller that saves them says where)."""

    def __init__(self, summary, partial, time, problem):
        rows = partial.t.size
        super().__init__(f"{summary}; error.partial holds the {rows} kept row{'s' if rows > 1 else ''} up to "
                         f"t = {partial.t[-1]:.6g} s")
        self.summary, self.partial, self.time, self.problem = summary, partial, time, problem


CHUNK_STEPS = 1024   # RK4 steps integrated between two checks of their states (one call each)
# |lambda| dt beyond which RK4 amplifies a mode of eigenvalue lambda: 2 sqrt 2 = 2.83 on the
# imaginary axis (an undamped oscillation), 2.79 on the negative real one.
RK4_STABILITY_LIMIT = 2.8


def fastest_mode(params: ShearerParams, x, f) -> float:
    """The largest |eigenvalue| (1/s) of the linearization at state x (10) under loads f (4, N)."""
    from .jacobian import jacobians   # the slow path of a failed run only

    return float(np.max(np.abs(np.linalg.eigvals(jacobians(x, f, params)[1]))))


OPEN_LOOP_CHECK = "check the parameters, the loads and x0 (docs/model.md, Physical validity bounds)"


def likely_cause(rate, dt, mode="the fastest mode", check=OPEN_LOOP_CHECK) -> str:
    """Why a run at step dt (s) left the model's bounds, most likely, from the largest |eigenvalue|
    `rate` (1/s) of its linearization at the start (mode: what that linearization is): the step
    against the fastest mode's period, or (inside RK4's stability) the motion itself (check: what
    to look at then)."""
    ratio = rate * dt
    mode = f"{mode} (|lambda| = {rate:.4g} 1/s at the start, 2 pi/|lambda| = {2 * math.pi / rate:.3g} s)"
    if ratio > RK4_STABILITY_LIMIT:
        return (f"likely cause: dt = {dt!r} s is too long for {mode}: |lambda| dt = {ratio:.3g} is beyond RK4's "
                f"stability limit {RK4_STABILITY_LIMIT:g}; use dt <= {RK4_STABILITY_LIMIT / rate:.2g} s")
    return (f"likely cause: the motion itself, not the step (|lambda| dt = {ratio:.3g} for {mode}, inside RK4's "
            f"stability limit {RK4_STABILITY_LIMIT:g}): {check}")


def simulate(params: ShearerParams, loads, t_end, dt, *, x0=None, every=1,
             F_cyl=(0.0, 0.0), tau_arm=(0.0, 0.0), backend=None) -> SimulationResult:
    """Integrate from x0 (rest by default) to t_end with fixed RK4 steps dt (s).

    loads: callable t -> (f1..f4) N, evaluated at every RK4 stage time.
    F_cyl: constant forces along the cylinders (N, pushing longer), on top of
    k3, c3, k4, c4 (zero them to drive the cylinders from outside).
    tau_arm: constant torques (tau_arm1, tau_arm2) on the ranging arms (N m, about +z: the
    drives' reaction, cutting-spec "Reaction on the machine"); (0, 0) gives the bits without them.
    every: keep every n-th step in the result (the first and, when t_end is a
    multiple of every*dt, the last state are always kept).
    backend: "python", "numba" or None for the default (see shearer_core.backend).
    loads may also be a shearer_core.cutting.PickLoads: the closed cutting loop (shearer_core.cutting_loop,
    Python), whose picks' own arm torques act (tau_arm is then refused).

    Every step's state is held to the doStep's check (model.state_problem: finite, within
    the physical bounds); the first that fails stops the run with a SimulationError naming
    its time and coordinate, the likely cause, and carrying the rows before it (.partial).
    The check reads the states only: a run that passes gives the unchecked RK4's bits.
    """
    if not isinstance(params, ShearerParams):
        raise TypeError("params must be a ShearerParams")
    from .cutting import PickLoads
    if isinstance(loads, PickLoads):
        if backend not in (None, "python"):
            raise ValueError(f"backend {backend!r}: the closed cutting loop runs in Python only")
        if tuple(np.asarray(tau_arm, dtype=float).reshape(-1)) != (0.0, 0.0):
            raise ValueError("tau_arm: with PickLoads the arm torques are the picks' own (cutting_loop)")
        from .cutting_loop import simulate_cutting
        return simulate_cutting(params, loads, t_end, dt, x0=x0, every=every, F_cyl=F_cyl)
    check_every(every)
    n_steps, times = stage_times(t_end, dt)
    start = checked_start(x0, params)
    table = sample_loads(loads, times)
    engine = backends.get(backend)
    x, p, port = engine.vector(start), engine.params(params.as_tuple()), engine.vector(port_vector(F_cyl, tau_arm))
    stage_loads, x_new, rk4_work = engine.matrix(table), engine.zeros(10), engine.zeros(6, 10)

    def advance(done, m, chunk, _outputs):
        # chunk row 0 is the chunk's start (x), rows 1..m its steps: the unchecked RK4 loop's arithmetic
        engine.integrate_into(x, float(dt), m, stage_loads[2 * done:2 * (done + m) + 1], port, p, 1, chunk,
                              x_new, rk4_work)
        return m

    run = run_checked(engine, p, start, n_steps, every, advance)
    kept = run.states.shape[0]
    result = SimulationResult(t=np.arange(kept) * (every * dt), q=run.states[:, :5], qd=run.states[:, 5:],
                              loads=table[:2 * (kept - 1) * every + 1:2 * every], params=params, backend=backend)
    if run.refused is not None:
        raise stopped(result, dt, run, likely_cause(fastest_mode(params, start, table[0]), dt))
    return result


def check_every(every) -> None:
    if isinstance(every, bool) or not (isinstance(every, int) and every >= 1):
        raise ValueError(f"every must be a whole number >= 1, got {every!r}")


def checked_start(x0, params: ShearerParams) -> list:
    """initial_state(x0), refused (naming the coordinate) when the doStep's check would refuse it."""
    start = initial_state(x0)
    problem = state_problem(start[:5], start[5:], params)
    if problem:
        raise ValueError(f"x0: initial {problem}")
    return start


@dataclass
class CheckedRun:
    """What run_checked kept: states (rows x 10) and outputs (rows x n) at the kept steps up to the
    last state that passed; refused: None, or (step, state) of the first refused one (step 1-based)."""

    states: np.ndarray
    outputs: np.ndarray
    refused: tuple | None


def run_checked(engine, p, start, n_steps, every, advance, n_outputs=0) -> CheckedRun:
    """n_steps steps from start, CHUNK_STEPS at a time, each chunk's states held to the doStep's check
    (trajectory_check.first_refused, one call a chunk) before any is kept; the first refused stops
    the run. every: keep every n-th step (and the start).

    advance(done, m, chunk, outputs) integrates steps done + 1 .. done + m: chunk (an engine matrix
    of CHUNK_STEPS + 1 rows of 10) gets the state at step done in row 0 and the steps in rows 1..;
    outputs (a numpy array, CHUNK_STEPS + 1 rows of n_outputs) the same rows of whatever else the
    caller keeps per step. It returns the rows it filled: m, or fewer when its last row's state is
    one it cannot go on from (taken as refused if the check passes it)."""
    chunk, outputs = engine.zeros(CHUNK_STEPS + 1, 10), np.zeros((CHUNK_STEPS + 1, n_outputs))
    check_work, where = engine.work(), engine.index()
    rows = n_steps // every + 1
    states, kept_outputs = np.empty((rows, 10)), np.empty((rows, n_outputs))
    states[0] = start
    done = 0   # steps integrated and checked
    while done < n_steps:
        m = min(CHUNK_STEPS, n_steps - done)
        filled = advance(done, m, chunk, outputs)
        if done == 0:
            kept_outputs[0] = outputs[0]
        bad = engine.first_refused(chunk, 1, filled + 1, p, check_work, where)
        if bad < 0 and filled < m:
            bad = filled
        good = m if bad < 0 else bad - 1   # chunk rows 1..good passed
        passed = np.asarray(chunk[:good + 1], dtype=float)
        first = every - done % every   # the chunk row of the next kept step
        span = slice((done + first) // every, (done + good) // every + 1)
        states[span], kept_outputs[span] = passed[first:good + 1:every], outputs[first:good + 1:every]
        if bad >= 0:
            end = (done + good) // every + 1
            return CheckedRun(states[:end], kept_outputs[:end], (done + bad, np.asarray(chunk[bad], dtype=float)))
        done += m
    return CheckedRun(states, kept_outputs, None)


def stopped(partial: SimulationResult, dt, run: CheckedRun, cause) -> SimulationError:
    """The error of a run whose step run.refused[0] reached the refused state run.refused[1];
    partial: the result of the rows kept before it; cause: likely_cause's verdict."""
    step, refused = run.refused
    problem = state_problem(refused[:5], refused[5:], partial.params) or "a state the doStep's check refuses"
    time = step * dt
    summary = (f"simulate stopped at t = {time:.6g} s (the RK4 step from {time - dt:.6g} s by dt = {dt!r} s): "
               f"{problem}; {cause}")
    return SimulationError(summary, partial, time, problem)


def observe(states, params: ShearerParams, backend=None) -> dict:
    """OBSERVABLES along a trajectory of states (N x 10)."""
    engine = backends.get(backend)
    out = engine.zeros(len(states), len(OBSERVABLES))
    engine.observe_into(engine.matrix(states), len(states), engine.params(params.as_tuple()), out)
    return dict(zip(OBSERVABLES, np.asarray(out, dtype=float).T))
