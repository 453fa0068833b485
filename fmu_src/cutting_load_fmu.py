"""CuttingLoad: FMI 2.0 co-simulation slave giving the drum loads f1..f4 (pythonfmu 0.7).

A thin adapter over shearer_core.loads: the paper's Eq. 8 (HarmonicLoads) or,
when the String parameter trace_file names a CSV, that recorded trace
(TraceLoads, linear interpolation, the first and last samples held outside
the recorded range, with a warning; other column names through the String
parameter trace_columns). The output at communication point t is f(t): a
fixed-step master hands it to the shearer, which holds it over
[t, t + H], exactly as fmpy holds an input table's sample at t. Nothing raises
out of a slave method; a bad trace file is logged at initialization and every
doStep is refused.
"""

from pythonfmu import Fmi2Slave
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

import shearer_fmi_glue as glue
from shearer_core.interface import CUTTING_LOAD
from shearer_core.loads import HarmonicLoads, TraceLoads
from shearer_core.stepper import checked_step
from shearer_core.trace_csv import parse_columns


class CuttingLoad(Fmi2Slave):
    author = "shearer-fmu"
    description = "drum cutting loads f1..f4: the paper's Eq. 8 or a recorded trace"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._values = {v.name: v.start for v in CUTTING_LOAD if v.causality == "parameter"}
        self._source = None        # set by a successful exit_initialization_mode
        self._init_error = None
        self._time = 0.0
        self._warned = False       # the trace's end has been reported once
        self._outputs = [0.0] * 4
        glue.register(self, CUTTING_LOAD, self._get, self._set)

    def _get(self, name):
        index = _OUTPUT_INDEX.get(name)
        return self._values[name] if index is None else self._outputs[index]

    def _set(self, name, value):
        glue.store(self, name, value, fixed=self._source is not None)

    # -- FMI life cycle ---------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._time = float(start_time)

    def exit_initialization_mode(self):
        try:
            self._source, self._init_error = self._new_source(), None
            self._update(self._time)
        except Exception as error:   # a bad file or parameter: never let pythonfmu see it
            self._source, self._init_error = None, f"initialization failed: {error}"
            self.log(self._init_error, Fmi2Status.error)

    def _new_source(self):
        path, names = self._values["trace_file"], self._values["trace_columns"]
        columns = parse_columns(names, "parameter trace_columns")
        if path:
            try:
                return TraceLoads.from_csv(path, hold=True, columns=columns)
            except OSError as error:
                raise ValueError(f"trace_file {path!r} cannot be read: {error.strerror or error}") from None
        if columns:
            self.log(f"parameter trace_columns = {names!r} is ignored: trace_file is empty (Eq. 8)",
                     Fmi2Status.warning)
        v = self._values
        return HarmonicLoads(**{name: [v[f"{name}_{i}"] for i in range(1, 5)]
                                for name in ("F0", "F", "omega", "beta")})

    def _update(self, t):
        loads = self._source(t)
        self._outputs = [float(x) for x in loads]
        if isinstance(self._source, TraceLoads) and not self._warned and \
                not self._source.time[0] <= t <= self._source.time[-1]:
            self._warned = True
            self.log(f"t = {t!r} s is outside the trace {self._source.source} "
                     f"[{float(self._source.time[0])!r}, {float(self._source.time[-1])!r}] s: "
                     "holding its end values", Fmi2Status.warning)

    def do_step(self, current_time, step_size):
        return glue.guarded_step(self, self._source is not None,
                                 lambda: self._advance(current_time, step_size), current_time)

    def _advance(self, current_time, step_size):
        checked_step(current_time, step_size, self._time, what="load source")
        self._update(current_time + step_size)
        self._time = current_time + step_size

    # -- FMU state ----------------------------------------------------------------------
    def _get_fmu_state(self):
        return {"values": dict(self._values), "source": self._source, "init_error": self._init_error,
                "time": self._time, "warned": self._warned, "outputs": list(self._outputs)}

    def _set_fmu_state(self, state):
        try:   # read everything first: a state that cannot be applied changes nothing
            values, source, init_error = dict(state["values"]), state["source"], state["init_error"]
            time, warned, outputs = state["time"], state["warned"], list(state["outputs"])
        except Exception as error:
            self.log(f"setting the FMU state failed, the instance is unchanged: {error!r}", Fmi2Status.error)
            return
        self._values, self._source, self._init_error = values, source, init_error
        self._time, self._warned, self._outputs = time, warned, outputs

    _fmu_state_to_bytes = staticmethod(glue.state_to_bytes)
    _fmu_state_from_bytes = staticmethod(glue.state_from_bytes)


_OUTPUT_INDEX = {v.name: i for i, v in enumerate(v for v in CUTTING_LOAD if v.causality == "output")}
