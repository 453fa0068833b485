"""NullShearer: the CoalShearer FMU's interface with no physics (benchmark baseline).

Same inputs, outputs and parameters (shearer_core.interface), same glue and
build (shearer_host.build with this script). doStep only advances time and
reports the held input f1 as output u, so a host still sees outputs change;
what a run of it costs is what the FMI host, pythonfmu and the variable
access cost, without the model.
"""
from pythonfmu import Fmi2Slave
from pythonfmu.default_experiment import DefaultExperiment

import shearer_fmi_glue as glue
from shearer_core import interface


class NullShearer(Fmi2Slave):
    author = "shearer-fmu"
    description = "CoalShearer's variables without the model: a baseline for benchmarks"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._values = {v.name: v.start for v in interface.INPUTS + interface.PARAMETERS}
        self._outputs = [0.0] * len(interface.OUTPUTS)
        self._time = 0.0
        glue.register(self, interface.VARIABLES, self._get, self._set)

    def _get(self, name):
        index = _OUTPUT_INDEX.get(name)
        return self._values[name] if index is None else self._outputs[index]

    def _set(self, name, value):
        self._values[name] = value

    def do_step(self, current_time, step_size):
        self._time = current_time + step_size
        self._outputs[0] = float(self._values["f1"])
        return True


_OUTPUT_INDEX = {v.name: i for i, v in enumerate(interface.OUTPUTS)}
