"""HydraulicCylinder: FMI 2.0 co-simulation slave for the shearer's hydraulic port (pythonfmu 0.7).

A thin adapter over shearer_core.hydraulics.CylinderStepper: inputs the stroke
deviation s and rate s_dot (connect shearer.s3, s3_dot or s4, s4_dot), output
F_cyl (connect to shearer.F_cyl1 or F_cyl2) and its impedance K_cyl, C_cyl
(to shearer.K_cyl1, C_cyl1 or K_cyl2, C_cyl2). Mode 1 (pressure_dynamics =
false) is the spring-damper -(k s + c s_dot); mode 2 an oil chamber with a
supply orifice. Outputs change only at initialization and in doStep (at the
end of the step, s extrapolated with the held s_dot), so none depends
directly on an input. Nothing raises out of a slave method.

fmi2GetDirectionalDerivative (through the shim's channel, `fmi_get_directional_derivative`):
the outputs' exact partial derivatives by the inputs s, s_dot at the cylinder's current
state and inputs, from the law (`CylinderStepper.partials`): dF_cyl/ds, dF_cyl/ds_dot are
the K, C a master gives the shearer's impedance port for a cylinder whose K_cyl, C_cyl it
does not connect (docs/cosimulation.md). They are what a doStep of zero length would give:
F_cyl itself changes only in doStep (the declared dependencies stay empty).

fmi2GetRealOutputDerivatives (`fmi_get_output_derivatives`, maxOutputDerivativeOrder = 2):
the outputs' time derivatives at the communication point, orders 1 and 2, taken at fixed
strokes: what the cylinder's own state adds (the supply flow; 0 for the spring-damper and
for K_cyl, C_cyl), the strokes' motion being K_cyl's and C_cyl's to carry
(shearer_core.hydraulics).
"""
import math
from dataclasses import fields

from pythonfmu import Fmi2Slave
from pythonfmu.default_experiment import DefaultExperiment

import shearer_fmi_glue as glue
from shearer_core.interface import HYDRAULIC_CYLINDER
from shearer_core.hydraulics import Chamber, CylinderStepper, SpringDamper
from shearer_core.state_bytes import FLOAT, TEXT, Optional, Record


@glue.slave
class HydraulicCylinder(Fmi2Slave):
    author = "shearer-fmu"
    description = "shearer rocker cylinder: spring-damper (mode 1) or oil chamber with supply (mode 2)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=1e-3)
    FMI_CAPABILITIES = {"providesDirectionalDerivative": "true",   # the build copies it into CoSimulation
                        "maxOutputDerivativeOrder": "2"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        glue.attach(self, _TABLE)
        self._stepper = None
        self._init_error = None
        self._start_time = 0.0
        self._real[_F_CYL], self._real[_P] = 0.0, self._real[_P_S]
        glue.register(self, _TABLE)

    def _update_provisional(self):
        """Before initialization the outputs follow the inputs and parameters set so far
        (kept as they are while those are invalid: initialization will say why)."""
        self._stale = False
        if self._stepper is None and self._init_error is None:
            try:   # quiet: warnings about the values are logged once, at exitInitializationMode
                self._publish(glue.quietly(lambda: self._new_stepper(self._real[_S], self._real[_S_DOT])))
            except Exception:
                pass

    # -- FMI life cycle ---------------------------------------------------------------
    setup_experiment = glue.remember_start_time

    def exit_initialization_mode(self):
        try:
            stepper = glue.logging_notes(self, lambda: self._new_stepper(self._real[_S], self._real[_S_DOT]))
            self._stepper, self._init_error = stepper, None
            self._publish(self._stepper)
            glue.fix_parameters(self, True)
        except Exception as error:   # invalid parameters: logged, every doStep refused
            self._stepper = None
            glue.initialization_failed(self, f"initialization failed: {error}")

    def _new_stepper(self, s=0.0, s_dot=0.0, values=None, start_time=None):
        v = _TABLE.values(self._real, self._other) if values is None else values
        law_class = Chamber if v["pressure_dynamics"] else SpringDamper
        law = law_class(**{f.name: v[f.name] for f in fields(law_class)})
        return CylinderStepper(law, max_step=v["rk4_max_step"], s=s, s_dot=s_dot,
                               start_time=self._start_time if start_time is None else start_time)

    def _publish(self, stepper):
        p = stepper.p
        real = self._real
        real[_F_CYL], real[_P] = stepper.F_cyl, real[_P_S] if math.isnan(p) else p
        real[_K_CYL], real[_C_CYL] = stepper.K_cyl, stepper.C_cyl

    def do_step(self, current_time, step_size):
        return glue.guarded_step(self, None if self._stepper is None else self._advance, current_time, step_size)

    def _advance(self, current_time, step_size):
        self._stepper.step(current_time, step_size, self._real[_S], self._real[_S_DOT])
        self._publish(self._stepper)

    def fmi_get_directional_derivative(self, unknowns, knowns, seed):
        """sum_j d unknowns_i / d knowns_j seed_j (value references): outputs by the inputs s, s_dot,
        at the current state and inputs (before initialization: those set so far). ValueError
        naming the variable for anything else."""
        for vr in knowns:
            if vr not in _KNOWNS:
                raise ValueError(f"directional derivative by {_name(vr)}: only the inputs s and s_dot are knowns")
        for vr in unknowns:
            if vr not in _UNKNOWNS:
                raise ValueError(f"directional derivative of {_name(vr)}: only the outputs F_cyl, p, K_cyl, "
                                 "C_cyl are unknowns")
        if len(seed) != len(knowns):
            raise ValueError(f"directional derivative with {len(seed)} seed values for {len(knowns)} knowns")
        stepper = self._stepper
        if stepper is None:   # before initialization, or it failed: the law of the values set so far
            try:
                stepper = glue.quietly(lambda: self._new_stepper(self._real[_S], self._real[_S_DOT]))
            except Exception as error:
                raise ValueError(f"no directional derivative: {self._init_error or error}") from None
        try:
            partials = stepper.partials(self._real[_S])
        except Exception as error:   # StepError for a non-finite or too large s
            raise ValueError(str(error)) from None
        return [sum(partials[_UNKNOWNS[u]][_KNOWNS[k]] * float(v) for k, v in zip(knowns, seed)) for u in unknowns]

    def fmi_get_output_derivatives(self, vrs, orders):
        """d^order y / dt^order at fixed strokes of the outputs F_cyl (N/s^order), p
        (Pa/s^order), K_cyl and C_cyl (0) at the current communication point.
        ValueError naming the variable for a request this FMU cannot answer."""
        stepper = self._stepper
        if stepper is None:
            raise ValueError("fmi2GetRealOutputDerivatives before a successful exitInitializationMode: "
                             "the cylinder has no state yet" + (f" ({self._init_error})" if self._init_error else ""))
        rates = {_F_CYL: stepper.F_cyl_rates, _P: stepper.p_rates}
        return glue.output_derivatives(self, vrs, orders,
                                       lambda vr, order: rates[vr][order - 1] if vr in rates else 0.0)

    # -- FMU state ----------------------------------------------------------------------
    @staticmethod
    def _state_schema():
        return _STATE_SCHEMA

    def _get_fmu_state(self):
        return {"values": glue.values_state(self), "init_error": self._init_error, "start_time": self._start_time,
                "stepper": None if self._stepper is None else self._stepper.get_state()}

    def _set_fmu_state(self, state):
        try:   # build everything first: a state that cannot be applied changes nothing
            glue.check_state(self, state)
            values = glue.checked_values_state(self, state["values"])
            init_error, start_time, stepper = state["init_error"], state["start_time"], None
            if state["stepper"] is not None:
                named = _TABLE.values(*values[:2])
                stepper = glue.quietly(lambda: self._new_stepper(values=named, start_time=start_time))
                stepper.set_state(state["stepper"])
        except Exception as error:
            glue.state_refused(self, error)
            return
        glue.restore_values(self, *values)
        self._init_error, self._start_time, self._stepper = init_error, start_time, stepper


_TABLE = glue.Table(HYDRAULIC_CYLINDER, "HydraulicCylinder")
_S, _S_DOT, _F_CYL, _P, _P_S, _K_CYL, _C_CYL = (_TABLE.vr[name] for name in
                                                ("s", "s_dot", "F_cyl", "p", "p_s", "K_cyl", "C_cyl"))
_KNOWNS = {_S: 0, _S_DOT: 1}   # value reference -> column of CylinderStepper.partials
_UNKNOWNS = {_F_CYL: "F_cyl", _P: "p", _K_CYL: "K_cyl", _C_CYL: "C_cyl"}
_NAMES = {vr: name for name, vr in _TABLE.vr.items()}


def _name(vr):
    return f"{_NAMES[vr]} (value reference {vr})" if vr in _NAMES else f"value reference {vr} (no such variable)"


# what _get_fmu_state gives, and all that fmi2DeSerializeFMUstate accepts
_STATE_SCHEMA = Record({"values": glue.values_schema(_TABLE), "init_error": Optional(TEXT), "start_time": FLOAT,
                        "stepper": Optional(CylinderStepper.STATE_SCHEMA)})
glue.one_class_per_instance(globals(), locals(), "HydraulicCylinder")
