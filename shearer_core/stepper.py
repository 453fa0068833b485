"""Co-simulation stepping: held inputs, RK4 substeps, transactional steps.

This is what one FMI doStep means for the shearer, free of any FMI library so
it can be tested directly and reused by every host adapter: the inputs are
held over the communication step H, which runs ceil(H / max_step) equal RK4
substeps; a step that fails leaves the state exactly as it was.

Hot path: the state, trial state, scratch and output buffers are kept between
steps; a step builds only the Python floats of the new state and observables
(for the bounds check) and refills the flat output list, in OUTPUT_NAMES
order, that a host reads by index.
"""
from __future__ import annotations

import math

from . import backend as backends
from .integrator import N_STATES
from .model import COORDINATES, OBSERVABLES, RATES, state_problem
from .params import ShearerParams, field_names

# A doStep may not ask for more substeps than this (~a minute of CPU at worst):
# a larger count is a unit slip in H or rk4_max_step, not a simulation.
MAX_SUBSTEPS = 10_000_000
MAX_INPUT = 1e12   # N; no drum or cylinder force comes near it
OUTPUT_NAMES = COORDINATES + RATES + OBSERVABLES
_LOAD_NAMES = ("f1", "f2", "f3", "f4")
# The hydraulic port's inputs in the kernel's port order (_kernel.PORT[0:6]), with units.
PORT_INPUTS = (("F_cyl1", "N"), ("F_cyl2", "N"), ("K_cyl1", "N/m"), ("C_cyl1", "N.s/m"),
               ("K_cyl2", "N/m"), ("C_cyl2", "N.s/m"))
_HYDRAULIC_FIELDS = ("k3", "k4", "c3", "c4")
_F_HYD = OUTPUT_NAMES.index("F_hyd1")


MIN_STEP = 1e-12   # s; a smaller RK4 substep is a unit slip, and H / max_step would overflow


def substep_count(H: float, max_step: float) -> int:
    """ceil(H / max_step), robust to round-off (1e-3 / 1e-4 is 10, not 11)."""
    return max(1, math.ceil(H / max_step * (1.0 - 1e-12)))


class StepError(ValueError):
    """A doStep that was refused; the state is unchanged."""


def checked_max_step(max_step) -> float:
    """The parameter rk4_max_step (s) as a float; ValueError naming it if unusable."""
    if isinstance(max_step, bool) or not (isinstance(max_step, (int, float)) and math.isfinite(max_step)
                                          and max_step >= MIN_STEP):
        raise ValueError(f"parameter rk4_max_step = {max_step!r} s must be finite and >= {MIN_STEP:g}")
    return float(max_step)


def checked_step(current_time, H, model_time, max_step=None, what="model") -> int:
    """Refuse (StepError) a doStep whose size or time is unusable; returns the
    substep count when max_step is given (else 1). Shared by every FMU's stepper."""
    if isinstance(H, bool) or not (isinstance(H, (int, float)) and math.isfinite(H) and H > 0):
        raise StepError(f"communication step size {H!r} s must be finite and > 0")
    if not (isinstance(current_time, (int, float)) and math.isfinite(current_time)) or \
            abs(current_time - model_time) > 1e-9 * max(1.0, abs(model_time)):
        raise StepError(f"doStep at t = {current_time!r} s, but the {what} is at t = {model_time!r} s")
    if max_step is None:
        return 1
    n = substep_count(H, max_step)
    if n > MAX_SUBSTEPS:
        raise StepError(f"communication step {H!r} s needs more than {MAX_SUBSTEPS} RK4 substeps "
                        f"of rk4_max_step = {max_step!r} s")
    return n


def checked_input(name, value, limit, unit) -> float:
    """An input value as a float; StepError naming it if not finite or beyond limit."""
    value = float(value)
    if not math.isfinite(value):
        raise StepError(f"input {name} = {value!r} is not finite; step refused, state unchanged")
    if abs(value) > limit:
        raise StepError(f"input {name} = {value!r} {unit} is beyond any physical value (|{name}| <= {limit:g})")
    return value


class HeldInputStepper:
    """Advances the shearer over communication steps with held inputs.

    params: ShearerParams; x0: 10 initial values (q then qd, m, rad, /s);
    max_step: largest RK4 substep (s); external_hydraulics: replace k3, c3,
    k4, c4 by the hydraulic port: over a step from strokes s_k, rates s_dot_k,
    cylinder i pushes with F_cyl_i + K_cyl_i (s - s_k) + C_cyl_i (s_dot - s_dot_k)
    (N, pushing longer; K_cyl = C_cyl = 0: a held force);
    backend: "python", "numba" or None (default, see shearer_core.backend).
    """

    def __init__(self, params: ShearerParams, x0=None, max_step=1e-3, *,
                 external_hydraulics=False, start_time=0.0, backend=None):
        self.params = params
        self.max_step = checked_max_step(max_step)
        self.external_hydraulics = bool(external_hydraulics)
        values = params.as_dict()
        if self.external_hydraulics:
            values.update(dict.fromkeys(_HYDRAULIC_FIELDS, 0.0))
        x0 = [0.0] * N_STATES if x0 is None else [float(v) for v in x0]
        problem = state_problem(x0[:5], x0[5:], params)
        if problem:
            raise ValueError(f"initial {problem}")
        self._engine = engine = backends.get(backend)
        self._p = engine.params([values[name] for name in field_names()])
        self._x, self._trial, self._scratch = engine.vector(x0), engine.vector(x0), engine.zeros(N_STATES)
        self._work = engine.zeros(6, N_STATES)
        self._f, self._port, self._end = engine.zeros(4), engine.zeros(10), engine.zeros(2)
        self._obs = engine.zeros(len(OBSERVABLES))
        self.time = float(start_time)
        self.last_substeps = 0
        self.applied_F_cyl = [0.0, 0.0]
        self.outputs = [0.0] * len(OUTPUT_NAMES)
        self._refresh_outputs()

    @property
    def x(self) -> list:
        """The state (q then qd) as a list of 10 floats."""
        return [float(v) for v in self._x]

    def step(self, current_time, H, loads, F_cyl=(0.0, 0.0), K_cyl=(0.0, 0.0), C_cyl=(0.0, 0.0)):
        """Advance from current_time by H with loads (f1..f4, N) and the port held.

        F_cyl (N), K_cyl (N/m), C_cyl (N.s/m): the hydraulic port of cylinders 1, 2,
        used only with external_hydraulics. Raises StepError (state untouched) on
        a bad step size, time, input, or a result that is not finite or not
        physically meaningful.
        """
        n = checked_step(current_time, H, self.time, self.max_step)
        _fill_checked(self._f, loads, _LOAD_NAMES, "N")
        port = self._port
        if self.external_hydraulics:
            values = (F_cyl[0], F_cyl[1], K_cyl[0], C_cyl[0], K_cyl[1], C_cyl[1])
            for i, ((name, unit), value) in enumerate(zip(PORT_INPUTS, values)):
                port[i] = checked_input(name, value, MAX_INPUT, unit)
        trial, engine = self._trial, self._engine
        trial[:] = self._x
        engine.advance_held(trial, H / n, n, self._f, port, self._p, self._scratch, self._work)
        engine.observables_into(trial[0:5], trial[5:10], self._p, self._obs)
        x, obs = engine.tolist(trial), engine.tolist(self._obs)   # Python floats, once
        problem = state_problem(x[0:5], x[5:10], self.params, s=obs[0:4])
        if problem:
            raise StepError(f"step from t = {current_time!r} s by {H!r} s refused, it would give {problem}; "
                            "state kept at the start of the step")
        self._x, self._trial = trial, self._x
        self.time = current_time + H
        self.last_substeps = n
        if self.external_hydraulics:   # the port's force at the end of the step
            engine.port_forces_into(trial[0:5], trial[5:10], port, self._p, self._end)
            self.applied_F_cyl = [float(self._end[0]), float(self._end[1])]
        self._refresh_outputs(x, obs)

    def _refresh_outputs(self, x=None, obs=None):
        """outputs = (q, qd, observables) of the current state, F_hyd from the host when external.

        x, obs: the state and its observables as lists of floats, if already at hand."""
        if x is None:
            self._engine.observables_into(self._x[0:5], self._x[5:10], self._p, self._obs)
            x, obs = self._engine.tolist(self._x), self._engine.tolist(self._obs)
        out = self.outputs          # filled in place: the FMU holds this very list
        out[0:N_STATES] = x
        out[N_STATES:] = obs
        if self.external_hydraulics:   # the cylinders are the host's: report what the port applied
            out[_F_HYD], out[_F_HYD + 1] = -self.applied_F_cyl[0], -self.applied_F_cyl[1]

    def output_dict(self) -> dict:
        return dict(zip(OUTPUT_NAMES, self.outputs))

    def get_state(self) -> dict:
        """A deep copy of everything a later `set_state` needs to continue bit for bit."""
        return {"x": self.x, "time": self.time, "last_substeps": self.last_substeps,
                "applied_F_cyl": list(self.applied_F_cyl)}

    def set_state(self, state: dict) -> None:
        for i, value in enumerate(state["x"]):
            self._x[i] = value
        self.time = state["time"]
        self.last_substeps = state["last_substeps"]
        self.applied_F_cyl = list(state["applied_F_cyl"])
        self._refresh_outputs()


def _fill_checked(target, values, names, unit):
    """Copy input values into a preallocated buffer, refusing non-finite or absurd ones."""
    for i, (name, value) in enumerate(zip(names, values)):
        target[i] = checked_input(name, value, MAX_INPUT, unit)
