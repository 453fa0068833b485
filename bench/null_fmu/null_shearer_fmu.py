"""NullShearer: the CoalShearer FMU's interface with no physics (benchmark baseline).

Same inputs, outputs and parameters (shearer_core.interface), same glue and
build (shearer_host.build with this script), so the same variable access
through the value-reference table. doStep only advances time and reports the
held input f1 as output u, so a host still sees outputs change; what a run of
it costs is what the FMI host, pythonfmu and the variable access cost,
without the model.
"""
from pythonfmu import Fmi2Slave
from pythonfmu.default_experiment import DefaultExperiment

import shearer_fmi_glue as glue
from shearer_core import interface
from shearer_core.state_bytes import FLOAT, Record


@glue.slave
class NullShearer(Fmi2Slave):
    author = "shearer-fmu"
    description = "CoalShearer's variables without the model: a baseline for benchmarks"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        glue.attach(self, _TABLE)
        self._time = 0.0
        glue.register(self, _TABLE)

    def exit_initialization_mode(self):
        glue.fix_parameters(self, True)

    def do_step(self, current_time, step_size):
        self._time = current_time + step_size
        self._real[_U] = self._real[_F1]
        return True

    # FMU state, as the other slaves (never raising): the values and the time
    @staticmethod
    def _state_schema():
        return _STATE_SCHEMA

    def _get_fmu_state(self):
        return {"values": glue.values_state(self), "time": self._time}

    def _set_fmu_state(self, state):
        try:
            glue.check_state(self, state)
            values, time = glue.checked_values_state(self, state["values"]), state["time"]
        except Exception as error:
            glue.state_refused(self, error)
            return
        glue.restore_values(self, *values)
        self._time = time


_TABLE = glue.Table(interface.VARIABLES, "NullShearer")
_U, _F1 = _TABLE.vr["u"], _TABLE.vr["f1"]
_STATE_SCHEMA = Record({"values": glue.values_schema(_TABLE), "time": FLOAT})
glue.one_class_per_instance(globals(), locals(), "NullShearer")
