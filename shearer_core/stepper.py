"""Co-simulation stepping: held inputs, RK4 substeps, transactional steps.

This is what one FMI doStep means for the shearer, free of any FMI library so
it can be tested directly and reused by every host adapter: the inputs are
held over the communication step H, which runs ceil(H / max_step) equal RK4
substeps; a step that fails leaves the state exactly as it was.
"""
from __future__ import annotations

import math

from ._kernel import observables_into
from .integrator import N_STATES, new_work, rk4_step
from .model import COORDINATES, ELEMENT_FORCES, OBSERVABLES, RATES, element_forces, state_problem
from .params import ShearerParams, field_names

# A doStep may not ask for more substeps than this (~a minute of CPU at worst):
# a larger count is a unit slip in H or rk4_max_step, not a simulation.
MAX_SUBSTEPS = 10_000_000
_LOAD_NAMES = ("f1", "f2", "f3", "f4")
_CYLINDER_INPUTS = ("F_cyl1", "F_cyl2")
_HYDRAULIC_FIELDS = ("k3", "k4", "c3", "c4")


def substep_count(H: float, max_step: float) -> int:
    """ceil(H / max_step), robust to round-off (1e-3 / 1e-4 is 10, not 11)."""
    return max(1, math.ceil(H / max_step * (1.0 - 1e-12)))


class StepError(ValueError):
    """A doStep that was refused; the state is unchanged."""


class HeldInputStepper:
    """Advances the shearer over communication steps with held inputs.

    params: ShearerParams; x0: 10 initial values (q then qd, m, rad, /s);
    max_step: largest RK4 substep (s); external_hydraulics: replace k3, c3,
    k4, c4 by the cylinder force inputs F_cyl1, F_cyl2 (N, pushing longer).
    """

    def __init__(self, params: ShearerParams, x0=None, max_step=1e-3, *,
                 external_hydraulics=False, start_time=0.0):
        if not (math.isfinite(max_step) and max_step > 0):
            raise ValueError(f"parameter rk4_max_step = {max_step!r} s must be finite and > 0")
        self.params = params
        self.max_step = float(max_step)
        self.external_hydraulics = bool(external_hydraulics)
        values = params.as_dict()
        if self.external_hydraulics:
            values.update(dict.fromkeys(_HYDRAULIC_FIELDS, 0.0))
        self._p = tuple(values[name] for name in field_names())
        self.x = [0.0] * N_STATES if x0 is None else [float(v) for v in x0]
        problem = state_problem(self.x[:5], self.x[5:], params)
        if problem:
            raise ValueError(f"initial {problem}")
        self.time = float(start_time)
        self.last_substeps = 0
        self.applied_F_cyl = [0.0, 0.0]
        self._work = new_work()
        self._scratch = [0.0] * N_STATES
        self._observables = [0.0] * len(OBSERVABLES)

    def step(self, current_time, H, loads, F_cyl=(0.0, 0.0)):
        """Advance from current_time by H with loads (f1..f4, N) and F_cyl held.

        Raises StepError (state untouched) on a bad step size, time, input, or a
        result that is not finite or not physically meaningful.
        """
        self._check_step(current_time, H)
        f = self._checked_inputs(loads, _LOAD_NAMES)
        F = self._checked_inputs(F_cyl, _CYLINDER_INPUTS) if self.external_hydraulics else [0.0, 0.0]
        n = substep_count(H, self.max_step)
        h = H / n
        x, x_new = list(self.x), self._scratch
        for _ in range(n):
            rk4_step(x, h, f, f, f, F, self._p, x_new, self._work)
            x, x_new = x_new, x
        problem = state_problem(x[:5], x[5:], self.params)
        if problem:
            raise StepError(f"step from t = {current_time!r} s by {H!r} s refused, it would give {problem}; "
                            "state kept at the start of the step")
        self.x, self._scratch = x, x_new
        self.time = current_time + H
        self.last_substeps = n
        self.applied_F_cyl = list(F)

    def _check_step(self, current_time, H):
        if not (isinstance(H, (int, float)) and math.isfinite(H) and H > 0):
            raise StepError(f"communication step size {H!r} s must be finite and > 0")
        if substep_count(H, self.max_step) > MAX_SUBSTEPS:
            raise StepError(f"communication step {H!r} s needs more than {MAX_SUBSTEPS} RK4 substeps "
                            f"of rk4_max_step = {self.max_step!r} s")
        if not math.isfinite(current_time) or abs(current_time - self.time) > 1e-9 * max(1.0, abs(self.time)):
            raise StepError(f"doStep at t = {current_time!r} s, but the model is at t = {self.time!r} s")

    @staticmethod
    def _checked_inputs(values, names):
        out = [float(v) for v in values]
        for name, value in zip(names, out):
            if not math.isfinite(value):
                raise StepError(f"input {name} = {value!r} is not finite; step refused, state unchanged")
            if abs(value) > 1e12:
                raise StepError(f"input {name} = {value!r} N is beyond any physical load (|{name}| <= 1e12 N)")
        return out

    def outputs(self) -> dict:
        """Every FMU output by name at the current state."""
        q, qd = self.x[:5], self.x[5:]
        observables_into(q, qd, self._p, self._observables)
        values = dict(zip(COORDINATES, q))
        values.update(zip(RATES, qd))
        values.update(zip(OBSERVABLES, self._observables))
        forces = element_forces(self._observables[0:4], self._observables[4:8], self.params).tolist()
        if self.external_hydraulics:   # the cylinders are the host's: report what it applied
            forces[2:4] = [-self.applied_F_cyl[0], -self.applied_F_cyl[1]]
        values.update(zip(ELEMENT_FORCES, forces))
        return values

    def get_state(self) -> dict:
        """A deep copy of everything a later `set_state` needs to continue bit for bit."""
        return {"x": list(self.x), "time": self.time, "last_substeps": self.last_substeps,
                "applied_F_cyl": list(self.applied_F_cyl)}

    def set_state(self, state: dict) -> None:
        self.x = list(state["x"])
        self.time = state["time"]
        self.last_substeps = state["last_substeps"]
        self.applied_F_cyl = list(state["applied_F_cyl"])
