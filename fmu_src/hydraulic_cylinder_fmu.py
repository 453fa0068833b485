"""HydraulicCylinder: FMI 2.0 co-simulation slave for the shearer's hydraulic port (pythonfmu 0.7).

A thin adapter over shearer_core.hydraulics.CylinderStepper: inputs the stroke
deviation s and rate s_dot (connect shearer.s3, s3_dot or s4, s4_dot), output
F_cyl (connect to shearer.F_cyl1 or F_cyl2). Mode 1 (pressure_dynamics =
false) is the spring-damper -(k s + c s_dot); mode 2 an oil chamber with a
supply orifice. Outputs change only at initialization and in doStep (F_cyl
at the end of the step, s extrapolated with the held s_dot), so none depends
directly on an input. Nothing raises out of a slave method.
"""
import math
from dataclasses import fields

from pythonfmu import Fmi2Slave
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

import shearer_fmi_glue as glue
from shearer_core.interface import HYDRAULIC_CYLINDER
from shearer_core.hydraulics import Chamber, CylinderStepper, SpringDamper


class HydraulicCylinder(Fmi2Slave):
    author = "shearer-fmu"
    description = "shearer rocker cylinder: spring-damper (mode 1) or oil chamber with supply (mode 2)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._values = {v.name: v.start for v in HYDRAULIC_CYLINDER if v.causality != "output"}
        self._stepper = None
        self._init_error = None
        self._start_time = 0.0
        self._outputs = {"F_cyl": 0.0, "p": self._values["p_s"]}
        self._provisional = (None, None)   # (start values, their outputs) before initialization
        glue.register(self, HYDRAULIC_CYLINDER, self._get, self._set)

    def _get(self, name):
        if name not in self._outputs:
            return self._values[name]
        if self._stepper is None and self._init_error is None:
            # quiet: warnings about the values are logged once, at exitInitializationMode
            return glue.provisional_outputs(
                self, lambda: self._outputs_of(glue.collecting_warnings(
                    lambda: self._new_stepper(self._values["s"], self._values["s_dot"]))[0]),
                dict(self._outputs))[name]
        return self._outputs[name]

    def _set(self, name, value):
        glue.store(self, name, value, fixed=self._stepper is not None and name in _PARAMETERS)

    # -- FMI life cycle ---------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._start_time = float(start_time)

    def exit_initialization_mode(self):
        try:
            stepper, notes = glue.collecting_warnings(
                lambda: self._new_stepper(self._values["s"], self._values["s_dot"]))
            for note in notes:   # e.g. a unit slip (PlausibilityWarning): accepted, but said
                self.log(note, Fmi2Status.warning)
            self._stepper, self._init_error = stepper, None
            self._publish()
        except Exception as error:   # invalid parameters: logged, every doStep refused
            self._stepper, self._init_error = None, f"initialization failed: {error}"
            self.log(self._init_error, Fmi2Status.error)

    def _new_stepper(self, s=0.0, s_dot=0.0, values=None, start_time=None):
        v = self._values if values is None else values
        law_class = Chamber if v["pressure_dynamics"] else SpringDamper
        law = law_class(**{f.name: v[f.name] for f in fields(law_class)})
        return CylinderStepper(law, max_step=v["rk4_max_step"], s=s, s_dot=s_dot,
                               start_time=self._start_time if start_time is None else start_time)

    def _publish(self):
        self._outputs = self._outputs_of(self._stepper)

    def _outputs_of(self, stepper):
        p = stepper.p
        return {"F_cyl": stepper.F_cyl, "p": self._values["p_s"] if math.isnan(p) else p}

    def do_step(self, current_time, step_size):
        return glue.guarded_step(self, self._stepper is not None,
                                 lambda: self._advance(current_time, step_size), current_time)

    def _advance(self, current_time, step_size):
        self._stepper.step(current_time, step_size, self._values["s"], self._values["s_dot"])
        self._publish()

    # -- FMU state ----------------------------------------------------------------------
    def _get_fmu_state(self):
        return {"values": dict(self._values), "outputs": dict(self._outputs), "init_error": self._init_error,
                "start_time": self._start_time,
                "stepper": None if self._stepper is None else self._stepper.get_state()}

    def _set_fmu_state(self, state):
        try:   # build everything first: a state that cannot be applied changes nothing
            values, outputs = dict(state["values"]), dict(state["outputs"])
            init_error, start_time, stepper = state["init_error"], state["start_time"], None
            if state["stepper"] is not None:
                stepper = glue.collecting_warnings(lambda: self._new_stepper(values=values,
                                                                             start_time=start_time))[0]
                stepper.set_state(state["stepper"])
        except Exception as error:
            self.log(f"setting the FMU state failed, the instance is unchanged: {error!r}", Fmi2Status.error)
            return
        self._values, self._outputs, self._init_error = values, outputs, init_error
        self._start_time, self._stepper = start_time, stepper

    _fmu_state_to_bytes = staticmethod(glue.state_to_bytes)
    _fmu_state_from_bytes = staticmethod(glue.state_from_bytes)


_PARAMETERS = frozenset(v.name for v in HYDRAULIC_CYLINDER if v.causality == "parameter")
