"""CoalShearer: FMI 2.0 co-simulation slave over shearer_core (pythonfmu 0.7).

A thin adapter: variables come from shearer_core.interface, one doStep is
shearer_core.stepper.HeldInputStepper.step. No physics here. Nothing raises
out of a slave method: errors are logged with fmi2Error status and doStep
returns False (fmi2Discard), leaving the state as it was.
"""
import math

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Status
from pythonfmu.default_experiment import DefaultExperiment

import shearer_fmi_glue as glue
from shearer_core import interface
from shearer_core.params import ShearerParams, field_names
from shearer_core.stepper import HeldInputStepper


class CoalShearer(Fmi2Slave):
    author = interface.AUTHOR
    description = interface.MODEL_DESCRIPTION
    default_experiment = DefaultExperiment(**interface.DEFAULT_EXPERIMENT)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._values = {v.name: v.start for v in interface.INPUTS + interface.PARAMETERS}
        self._stepper = None       # set by a successful exit_initialization_mode
        self._init_error = None    # why initialization failed, repeated by every doStep
        self._provisional = (None, None)   # (start values, their outputs) before initialization
        self._start_time = 0.0
        self._outputs = [0.0] * len(interface.OUTPUTS)   # the stepper's list once initialized
        glue.register(self, interface.VARIABLES, self._get, self._set)

    # -- variable access (never raises) ---------------------------------------------
    def _get(self, name):
        index = _OUTPUT_INDEX.get(name)
        if index is None:
            return self._values[name]
        if self._stepper is None and self._init_error is None:
            return self._provisional_outputs()[index]
        return self._outputs[index]

    def _provisional_outputs(self):
        # quiet: warnings about the values are logged once, at exitInitializationMode
        return glue.provisional_outputs(
            self, lambda: glue.collecting_warnings(lambda: self._new_stepper(self._values))[0].outputs,
            [0.0] * len(interface.OUTPUTS))

    def _set(self, name, value):
        glue.store(self, name, value, fixed=self._stepper is not None and name in _PARAMETERS)

    # -- FMI life cycle ---------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._start_time = float(start_time)

    def exit_initialization_mode(self):
        try:
            stepper, notes = glue.collecting_warnings(lambda: self._new_stepper(self._values))
            for note in notes:   # e.g. a unit slip (PlausibilityWarning): accepted, but said
                self.log(note, Fmi2Status.warning)
            self._stepper, self._init_error = stepper, None
            self._outputs = self._stepper.outputs
        except ValueError as error:
            self._stepper, self._init_error = None, f"initialization failed: {error}"
            self.log(self._init_error, Fmi2Status.error)
        except Exception as error:  # never let pythonfmu see an exception (fmi2Fatal)
            self._stepper, self._init_error = None, f"initialization failed: internal error {error!r}"
            self.log(self._init_error, Fmi2Status.error)

    def _new_stepper(self, values, start_time=None):
        params = ShearerParams(**{name: values[name] for name in field_names()})
        x0 = [values[name] for name in interface.INITIAL_STATE]
        for name, value in zip(interface.INITIAL_STATE, x0):
            if not math.isfinite(value):
                raise ValueError(f"parameter {name} = {value!r} is not finite")
        return HeldInputStepper(params, x0, values["rk4_max_step"],
                                external_hydraulics=values["external_hydraulics"],
                                start_time=self._start_time if start_time is None else start_time)

    def do_step(self, current_time, step_size):
        return glue.guarded_step(self, self._stepper is not None,
                                 lambda: self._advance(current_time, step_size), current_time)

    def _advance(self, current_time, step_size):
        v = self._values
        self._stepper.step(current_time, step_size, (v["f1"], v["f2"], v["f3"], v["f4"]),
                           (v["F_cyl1"], v["F_cyl2"]))

    # -- FMU state: a full deep copy, so a master can roll back ----------------------
    def _get_fmu_state(self):
        return {"values": dict(self._values), "outputs": list(self._outputs),
                "init_error": self._init_error, "start_time": self._start_time,
                "stepper": None if self._stepper is None else self._stepper.get_state()}

    def _set_fmu_state(self, state):
        try:   # build everything first: a state that cannot be applied changes nothing
            values, start_time = dict(state["values"]), state["start_time"]
            outputs, stepper, init_error = list(state["outputs"]), None, state["init_error"]
            if state["stepper"] is not None:   # the parameters travel with the state: any instance takes it
                stepper = glue.collecting_warnings(lambda: self._new_stepper(values, start_time))[0]
                stepper.set_state(state["stepper"])
                outputs = stepper.outputs
        except Exception as error:
            self.log(f"setting the FMU state failed, the instance is unchanged: {error!r}", Fmi2Status.error)
            return
        self._values, self._start_time, self._outputs = values, start_time, outputs
        self._stepper, self._init_error = stepper, init_error

    _fmu_state_to_bytes = staticmethod(glue.state_to_bytes)
    _fmu_state_from_bytes = staticmethod(glue.state_from_bytes)


_PARAMETERS = frozenset(v.name for v in interface.PARAMETERS)
_OUTPUT_INDEX = {v.name: i for i, v in enumerate(interface.OUTPUTS)}
