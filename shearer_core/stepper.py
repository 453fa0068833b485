"""Co-simulation stepping: held inputs, RK4 substeps, transactional steps.

This is what one FMI doStep means for the shearer, free of any FMI library so
it can be tested directly and reused by every host adapter: the inputs are
held over the communication step H, which runs ceil(H / max_step) equal RK4
substeps; a step that fails leaves the state exactly as it was.

Hot path: one call of the engine's do_step (shearer_core.dostep: input
checks, substeps, bounds check, outputs) on buffers kept between steps; then
the flat output list, in OUTPUT_NAMES order, that a host reads by index is
refilled from the engine's output buffer. An FMU that keeps its variables in
one buffer hands the stepper views of it (`use_buffers`) and steps with
`step_inputs`, which copies nothing.
"""
from __future__ import annotations

import math

from . import backend as backends
from . import dostep
from .dostep import MAX_INPUT, N_INPUTS, N_OUTPUTS
from .integrator import N_STATES
from .model import COORDINATES, OBSERVABLES, RATES, state_problem
from .params import ShearerParams
from .state_bytes import FLOAT, INT, Floats, Record

# A doStep may not ask for more substeps than this (~a minute of CPU at worst):
# a larger count is a unit slip in H or rk4_max_step, not a simulation.
MAX_SUBSTEPS = 10_000_000
OUTPUT_NAMES = COORDINATES + RATES + OBSERVABLES
assert len(OUTPUT_NAMES) == N_OUTPUTS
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
    backend: "python", "numba", None (default, see shearer_core.backend), or an
    engine object with the same doStep interface (shearer_core.compiled.load(path),
    the compiled C).

    One step is one call of the engine's `do_step` (shearer_core.dostep); a
    refused step's message is built afterwards, on that slow path, by the same
    checks (checked_input, state_problem) that define it.
    """

    def __init__(self, params: ShearerParams, x0=None, max_step=1e-3, *,
                 external_hydraulics=False, start_time=0.0, backend=None):
        self.params = params
        self.max_step = checked_max_step(max_step)
        self.external_hydraulics = bool(external_hydraulics)
        x0 = [0.0] * N_STATES if x0 is None else [float(v) for v in x0]
        problem = state_problem(x0[:5], x0[5:], params)
        if problem:
            raise ValueError(f"initial {problem}")
        self._engine = engine = backend if hasattr(backend, "do_step") else backends.get(backend)
        self._p = engine.params(params.as_tuple())   # do_step zeroes k3 k4 c3 c4 itself when external
        self._x = engine.vector(x0)
        self._inputs = engine.zeros(N_INPUTS)   # what do_step reads (see use_buffers)
        self._held = engine.zeros(N_INPUTS)     # _refresh_outputs' own inputs: never the caller's
        self._work, self._where = engine.work(), engine.index()
        # what do_step writes; the `outputs` list copies it in step(), not in step_inputs()
        self.output_buffer = engine.zeros(N_OUTPUTS)
        self._bind()
        self._memo = (None, 0)   # (H, its substep count) of the last accepted step size
        self.time = float(start_time)
        self.last_substeps = 0
        self.applied_F_cyl = [0.0, 0.0]
        self.outputs = [0.0] * N_OUTPUTS
        self._refresh_outputs()

    @property
    def backend(self) -> str:
        """The name of the engine that runs the steps: python, numba or c."""
        return self._engine.name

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
        inputs = self._inputs
        inputs[0], inputs[1], inputs[2], inputs[3] = (float(v) for v in loads)
        if self.external_hydraulics:
            inputs[4], inputs[5] = float(F_cyl[0]), float(F_cyl[1])
            inputs[6], inputs[7], inputs[8], inputs[9] = (float(K_cyl[0]), float(C_cyl[0]),
                                                          float(K_cyl[1]), float(C_cyl[1]))
        self.step_inputs(current_time, H)
        self.outputs[:] = self._engine.tolist(self.output_buffer)   # in place: callers may hold this list

    def step_inputs(self, current_time, H):
        """Advance from current_time by H with the inputs (dostep.INPUTS order) already
        in the input buffer: the FMU's hot path, after `use_buffers`. The outputs are
        in `output_buffer` (the `outputs` list is left as it was). Raises StepError as `step`."""
        if H == self._memo[0] and current_time == self.time:   # the usual step: checked before
            n = self._memo[1]
        else:
            n = checked_step(current_time, H, self.time, self.max_step)
            self._memo = (H, n)
        status = self._call(H, n)
        if status != dostep.OK:
            raise StepError(self._refusal(status, int(self._where[0]), current_time, H))
        self.time = current_time + H
        self.last_substeps = n
        if self.external_hydraulics:   # F_hyd = minus the port's force at the step's end
            out = self.output_buffer
            self.applied_F_cyl = [-float(out[_F_HYD]), -float(out[_F_HYD + 1])]

    def use_buffers(self, inputs, outputs):
        """Read the inputs from, and write the outputs into, these buffers of the
        engine's kind (N_INPUTS and N_OUTPUTS values, e.g. views of an FMU's variable
        buffer) from now on: `step_inputs` then copies nothing. The current outputs
        are written into `outputs`; `inputs` keeps what the caller put there (None:
        the stepper's own input buffer stays, for `step`)."""
        for i in range(N_OUTPUTS):
            outputs[i] = self.output_buffer[i]
        if inputs is not None:   # None: keep reading them from the stepper's own buffer (step fills it)
            self._inputs = inputs
        self.output_buffer = outputs
        self._bind()

    def _bind(self):
        self._call = self._engine.bind(self._x, self._inputs, self._p, self.external_hydraulics,
                                       self.output_buffer, self._work, self._where)

    def _refusal(self, status, where, current_time, H) -> str:
        """The message of a step do_step refused (the slow path: the defining checks run again)."""
        if status in (dostep.INPUT_NOT_FINITE, dostep.INPUT_TOO_LARGE):
            try:
                checked_input(dostep.INPUTS[where], self._inputs[where], MAX_INPUT, dostep.INPUT_UNITS[where])
            except StepError as error:
                return str(error)
        elif status == dostep.STATE_REFUSED:
            x = self._engine.refused_state(self._work)
            problem = state_problem(x[0:5], x[5:10], self.params)
            if problem:
                return (f"step from t = {current_time!r} s by {H!r} s refused, it would give {problem}; "
                        "state kept at the start of the step")
        return (f"step from t = {current_time!r} s by {H!r} s refused with status {status} at {where} "
                "(internal error: the checks disagree); state kept at the start of the step")

    def _refresh_outputs(self):
        """outputs = (q, qd, observables) of the current state, F_hyd = minus the
        port's last force when the cylinders are external."""
        inputs = self._held
        for i in range(4, N_INPUTS):   # a held force equal to the last applied one
            inputs[i] = 0.0
        inputs[4], inputs[5] = self.applied_F_cyl
        self._engine.outputs(self._x, inputs, self._p, self.external_hydraulics, self.output_buffer, self._work)
        self.outputs[:] = self._engine.tolist(self.output_buffer)

    # what get_state gives (shearer_core.state_bytes.check): a serialized state is held to it
    STATE_SCHEMA = Record({"x": Floats(N_STATES, finite=True), "time": FLOAT, "last_substeps": INT,
                           "applied_F_cyl": Floats(2, finite=True)})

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
