"""CuttingLoad: FMI 2.0 co-simulation slave giving the drum loads f1..f4 (pythonfmu 0.7).

A thin adapter over shearer_core.loads: the paper's Eq. 8 (HarmonicLoads) or,
when the String parameter trace_file names a CSV, that recorded trace
(TraceLoads, linear interpolation, the first and last samples held outside
the recorded range, with a warning; other column names through the String
parameter trace_columns). The output at communication point t is f(t): a
fixed-step master hands it to the shearer, which holds it over
[t, t + H], exactly as fmpy holds an input table's sample at t, unless the
master also hands on f's time derivatives at t (maxOutputDerivativeOrder = 2,
fmi2GetRealOutputDerivatives: `fmi_get_output_derivatives`, answered through
the linux64 shim): exact for Eq. 8, the interpolant's for a trace (the slope of
the segment ahead, order 2 zero: `TraceLoads.derivative`). Nothing raises
out of a slave method; a bad trace file is logged at initialization and every
doStep is refused.
"""

from pythonfmu import Fmi2Slave
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

import shearer_fmi_glue as glue
from shearer_core.interface import CUTTING_LOAD
from shearer_core.loads import HarmonicLoads, TraceLoads
from shearer_core.state_bytes import BOOL, FLOAT, TEXT, Floats, Optional, Record
from shearer_core.stepper import checked_step
from shearer_core.trace_csv import parse_columns


@glue.slave   # the loads are 0 until initialization
class CuttingLoad(Fmi2Slave):
    author = "shearer-fmu"
    description = "drum cutting loads f1..f4: the paper's Eq. 8 or a recorded trace"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=1e-3)
    FMI_CAPABILITIES = {"maxOutputDerivativeOrder": "2"}   # the build copies it into CoSimulation

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        glue.attach(self, _TABLE)
        self._source = None        # set by a successful exit_initialization_mode
        self._trace = None         # the trace's samples as plain data, for FMU states (None: Eq. 8)
        self._init_error = None
        self._time = 0.0
        self._warned = False       # the trace's end has been reported once
        glue.register(self, _TABLE)

    # -- FMI life cycle ---------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._time = float(start_time)

    def exit_initialization_mode(self):
        try:
            self._source, self._init_error = self._new_source(), None
            self._trace = _trace_data(self._source)
            self._update(self._time)
            glue.fix_parameters(self, True)
        except Exception as error:   # a bad file or parameter: never let pythonfmu see it
            self._source = self._trace = None
            glue.initialization_failed(self, f"initialization failed: {error}")

    def _new_source(self):
        v = _TABLE.values(self._real, self._other)
        path, names = v["trace_file"], v["trace_columns"]
        columns = parse_columns(names, "parameter trace_columns")
        if path:
            try:
                return TraceLoads.from_csv(path, hold=True, columns=columns)
            except OSError as error:
                raise ValueError(f"trace_file {path!r} cannot be read: {error.strerror or error}") from None
        if columns:
            self.log(f"parameter trace_columns = {names!r} is ignored: trace_file is empty (Eq. 8)",
                     Fmi2Status.warning)
        return _harmonic(v)

    def _update(self, t):
        loads = self._source(t)
        self._real[0:4] = [float(x) for x in loads]   # f1..f4 are value references 0..3
        if isinstance(self._source, TraceLoads) and not self._warned and \
                not self._source.time[0] <= t <= self._source.time[-1]:
            self._warned = True
            self.log(f"t = {t!r} s is outside the trace {self._source.source} "
                     f"[{float(self._source.time[0])!r}, {float(self._source.time[-1])!r}] s: "
                     "holding its end values", Fmi2Status.warning)

    def do_step(self, current_time, step_size):
        return glue.guarded_step(self, None if self._source is None else self._advance, current_time, step_size)

    def _advance(self, current_time, step_size):
        checked_step(current_time, step_size, self._time, what="load source")
        self._update(current_time + step_size)
        self._time = current_time + step_size

    def fmi_get_output_derivatives(self, vrs, orders):
        """d^order f_i / dt^order at the current communication point (N/s^order): what a
        master hands the shearer's fmi2SetRealInputDerivatives. ValueError naming the
        variable for a request this FMU cannot answer (the shim: fmi2Error)."""
        if self._source is None:
            raise ValueError("fmi2GetRealOutputDerivatives before a successful exitInitializationMode: "
                             "the loads are not defined yet" + (f" ({self._init_error})" if self._init_error else ""))
        return glue.output_derivatives(self, vrs, orders,
                                       lambda vr, order: self._source.derivative(self._time, order)[vr])

    # -- FMU state: plain data; a trace travels with its samples (the file may be gone) -----
    @staticmethod
    def _state_schema():
        return _STATE_SCHEMA

    def _get_fmu_state(self):   # the trace's lists are shared, never changed
        return {"values": glue.values_state(self), "initialized": self._source is not None, "trace": self._trace,
                "init_error": self._init_error, "time": self._time, "warned": self._warned}

    def _set_fmu_state(self, state):
        try:   # build everything first: a state that cannot be applied changes nothing
            glue.check_state(self, state)
            values, trace = glue.checked_values_state(self, state["values"]), state["trace"]
            init_error, time, warned = state["init_error"], state["time"], state["warned"]
            source = None
            if trace is not None and trace is self._trace:
                source = self._source
            elif trace is not None:
                source = _trace_source(trace)
            elif state["initialized"]:
                source = _harmonic(_TABLE.values(*values[:2]))
        except Exception as error:
            glue.state_refused(self, error)
            return
        glue.restore_values(self, *values)
        self._source, self._trace = source, trace
        self._init_error, self._time, self._warned = init_error, time, warned


def _harmonic(v):
    """Eq. 8 with the parameters F0_i, F_i, omega_i, beta_i of {name: value} v."""
    return HarmonicLoads(**{name: [v[f"{name}_{i}"] for i in range(1, 5)]
                            for name in ("F0", "F", "omega", "beta")})


def _trace_data(source):
    """A TraceLoads' samples as an FMU state holds them (None for Eq. 8)."""
    if not isinstance(source, TraceLoads):
        return None
    return {"time": source.time.tolist(), "loads": source.loads.ravel().tolist(), "source": source.source}


def _trace_source(trace):
    """_trace_data's inverse (the samples are checked again by TraceLoads)."""
    time, loads = trace["time"], trace["loads"]
    if len(loads) != 4 * len(time):
        raise ValueError(f"a trace of {len(time)} times and {len(loads)} loads (4 per time)")
    rows = [loads[4 * i:4 * i + 4] for i in range(len(time))]
    return TraceLoads(time, rows, hold=True, source=trace["source"])


_TABLE = glue.Table(CUTTING_LOAD, "CuttingLoad")
assert [_TABLE.vr[name] for name in ("f1", "f2", "f3", "f4")] == [0, 1, 2, 3]
# what _get_fmu_state gives, and all that fmi2DeSerializeFMUstate accepts
_STATE_SCHEMA = Record({"values": glue.values_schema(_TABLE), "initialized": BOOL,
                        "trace": Optional(Record({"time": Floats(), "loads": Floats(), "source": TEXT})),
                        "init_error": Optional(TEXT), "time": FLOAT, "warned": BOOL})
glue.one_class_per_instance(globals(), locals(), "CuttingLoad")
