"""Run the CoalShearer FMU with fmpy, with shearer_core's arguments and names.

`simulate_fmu(params, loads, t_end, dt)` mirrors `shearer_core.simulate`: the
loads are sampled at the communication points and given to fmpy as an input
table (the FMU holds each sample over its step), and the result is a dict of
columns named like `SimulationResult.columns()`, 'time' first.

With `input_derivatives=True` (an FMU that canInterpolateInputs) the table's own
derivatives go along: at each t_k, after the values, fmi2SetRealInputDerivatives
gives f1..f4 the slope of the table's piecewise-linear interpolant over the step
ahead, (f(t_k+1) - f(t_k)) / H (`TraceLoads.derivative` on the table, order 1;
its order 2 is 0). The FMU's f(t_k) + slope tau is then the interpolant itself
over [t_k, t_k+1]. fmpy.simulate_fmu's own set_input_derivatives cannot serve:
fmpy 0.3.32 takes, at a table time, the slope of the segment behind it (and 0 at
the first), and sizes its derivative buffer for 9 inputs. So that run is our
loop over fmpy's FMU2Slave, the same calls fmpy makes plus the derivatives.

An FMI 3.0 FMU has no input derivatives; one that providesIntermediateUpdate gets the
same interpolant through intermediate update instead (`simulate_with_intermediate_update`):
f1..f4 are its required intermediate variables, and at each intermediate update inside the
step from t_k the callback sets them to f(t_k) + slope (time - t_k), what the FMI 2.0
FMU computes from the derivatives (to round-off in time - t_k).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from shearer_core.interface import INITIAL_STATE, INPUTS, OUTPUTS
from shearer_core.loads import LOAD_COLUMNS, TraceLoads
from shearer_core.params import ShearerParams
from shearer_core.simulation import sample_loads, stage_times

from .layout import fmu_path
from .refusal import FMI3_LOGGING_ON, FmuLog, columns_of, fmpy_simulate

DEFAULT_FMU = fmu_path()   # ./build/CoalShearer.fmu
# the FMU's other inputs (the hydraulic port, the arm torques), unused here: held at their start values
PORT_INPUTS = {v.name: v.start for v in INPUTS if v.name not in LOAD_COLUMNS}


def input_table(loads, t_end, dt) -> np.ndarray:
    """fmpy input: a structured array (time, f1..f4, and every other input of the FMU,
    PORT_INPUTS, at its start value) at every communication point: fmpy is given every
    input, so it has none to warn of."""
    n_steps, _ = stage_times(t_end, dt)
    times = np.arange(n_steps + 1) * dt
    table = sample_loads(loads, times)
    names = LOAD_COLUMNS + tuple(PORT_INPUTS)
    signals = np.zeros(times.size, dtype=[("time", float)] + [(c, float) for c in names])
    signals["time"] = times
    for j, name in enumerate(LOAD_COLUMNS):
        signals[name] = table[:, j]
    for name, start in PORT_INPUTS.items():
        signals[name] = start
    return signals


def start_values(params: ShearerParams, x0=None, **extra) -> dict:
    """FMU start values for a parameter set, an initial state and extra parameters."""
    values = params.as_dict()
    if x0 is not None:
        values.update(zip(INITIAL_STATE, (float(v) for v in x0)))
    values.update(extra)
    return values


def table_derivatives(table) -> np.ndarray:
    """d/dt of f1..f4 at each of the table's times: the slope of its piecewise-linear
    interpolant over the step ahead (0 at the last time), shape (rows, 4)."""
    loads = np.stack([table[name] for name in LOAD_COLUMNS], axis=-1)
    return TraceLoads(table["time"], loads, hold=True, source="input table").derivative(table["time"], 1)


def simulate_fmu(params: ShearerParams, loads, t_end, dt, *, x0=None, fmu=DEFAULT_FMU,
                 rk4_max_step=None, input_derivatives=False, extra_start_values=None, **fmpy_options) -> dict:
    """Run the FMU from 0 to t_end with communication step dt; returns name -> array.

    rk4_max_step defaults to dt (one RK4 step per communication step, as the core).
    extra_start_values: the FMU's other start values (name -> value as its type), set after
    params, x0 and rk4_max_step (so they may name those too).
    input_derivatives: hand the FMU the table's derivatives (see the module docstring);
    the FMU must declare canInterpolateInputs. A refused step or call raises
    refusal.FmuRefused, naming the time and the FMU's reason, with the rows before it.
    """
    fmu = Path(fmu)
    if not fmu.exists():
        raise FileNotFoundError(f"{fmu} not found: build it with `make fmu`")
    outputs = [v.name for v in OUTPUTS] + list(LOAD_COLUMNS)
    values = {**start_values(params, x0, rk4_max_step=rk4_max_step or dt), **(extra_start_values or {})}
    table = input_table(loads, t_end, dt)
    if input_derivatives:
        from fmpy import read_model_description
        if read_model_description(str(fmu)).fmiVersion.startswith("3."):
            return simulate_with_intermediate_update(fmu, values, table, t_end, outputs)
        return simulate_with_derivatives(fmu, values, table, t_end, outputs)
    return columns_of(fmpy_simulate(fmu, start_time=0.0, stop_time=t_end, output_interval=dt,
                                    start_values=values, input=table, output=outputs, **fmpy_options))


def simulate_with_derivatives(fmu, values, table, t_end, outputs, order=1) -> dict:
    """fmpy.simulate_fmu's co-simulation calls on FMU2Slave (the same steps t_k+1 - t_k
    between the table's times), with fmi2SetRealInputDerivatives of f1..f4
    (table_derivatives) after the table's values at each t_k; order 0: none, fmpy's run."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu))
    if order and not md.coSimulation.canInterpolateInputs:
        raise ValueError(f"{fmu}: input derivatives asked for, but it does not declare canInterpolateInputs")

    def start(slave, rated, log):
        from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
        from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE
        from fmpy import calloc, free

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(log.fmi2)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        slave._shearer_callbacks = callbacks   # alive as long as the instance
        slave.instantiate(callbacks=callbacks)
        slave.setupExperiment(startTime=0.0, stopTime=t_end)

    def before_step(slave, rated, k, slopes):   # after the values, which reset the derivatives
        if order:
            slave.setRealInputDerivatives(rated, [1] * len(rated), [float(v) for v in slopes[k]])

    return _table_run(md, fmu, FMU2Slave, values, table, outputs, start, lambda slave: slave.enterInitializationMode(),
                      before_step)


def simulate_with_intermediate_update(fmu, values, table, t_end, outputs) -> dict:
    """simulate_with_derivatives for an FMI 3.0 FMU that providesIntermediateUpdate: on fmpy's
    FMU3Slave, f1..f4 required intermediate variables, set at each intermediate update inside
    the step from t_k to the table's interpolant there, f(t_k) + slope (time - t_k)
    (table_derivatives' slope over the step ahead)."""
    from fmpy import read_model_description
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(fmu))
    if not md.coSimulation.providesIntermediateUpdate:
        raise ValueError(f"{fmu}: the table's interpolant asked for, but this FMI 3.0 FMU does not declare "
                         "providesIntermediateUpdate (run it with --hold-inputs)")
    step = {"slave": None, "rated": [], "t": 0.0, "base": [], "slope": [], "failed": None}

    def intermediate_update(env, time, set_requested, get_allowed, finished, can_return_early, early, early_time):
        try:   # nothing may cross the FMU's C frames
            tau = time - step["t"]
            step["slave"].setFloat64(step["rated"], [u + tau * v for u, v in zip(step["base"], step["slope"])])
        except Exception as error:
            step["failed"] = error

    def start(slave, rated, log):
        step.update(slave=slave, rated=rated)
        slave.instantiate(intermediateUpdate=intermediate_update, requiredIntermediateVariables=rated,
                          loggingOn=FMI3_LOGGING_ON, logMessage=log.fmi3)

    def before_step(slave, rated, k, slopes):
        step.update(t=float(table["time"][k]), base=[float(table[name][k]) for name in LOAD_COLUMNS],
                    slope=[float(v) for v in slopes[k]])

    def after_step(k):
        if step["failed"] is not None:
            raise RuntimeError(f"intermediate update in the step from t = {float(table['time'][k])} s failed: "
                               f"{step['failed']}")

    return _table_run(md, fmu, FMU3Slave, values, table, outputs, start,
                      lambda slave: slave.enterInitializationMode(startTime=0.0, stopTime=t_end),
                      before_step, after_step)


def _table_run(md, fmu, slave_class, values, table, outputs, start, enter_initialization, before_step,
               after_step=None) -> dict:
    """fmpy.simulate_fmu's co-simulation calls on an FMU2Slave or FMU3Slave: start(slave, rated
    value references, refusal.FmuLog) instantiates, the start values, the table's first row in
    initialization mode, then at each t_k the row, before_step(slave, rated, k,
    table_derivatives), doStep to t_k+1, after_step(k), the outputs. Returns name -> array,
    'time' first; a refused call raises refusal.FmuRefused with the rows before it."""
    import shutil

    from fmpy import extract
    from fmpy.fmi1 import FMICallException
    from fmpy.simulation import apply_start_values, settable_in_initialization_mode, settable_in_instantiated

    variables = {v.name: v for v in md.modelVariables}
    names = [name for name in table.dtype.names[1:] if name in variables]
    vrs = [variables[name].valueReference for name in names]
    rated = [variables[name].valueReference for name in LOAD_COLUMNS]
    slopes, read = table_derivatives(table), [variables[name].valueReference for name in outputs]
    unzipped = extract(str(fmu))
    slave = slave_class(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName="shearer")
    fmi3 = md.fmiVersion.startswith("3.")
    set_reals, get_reals = (slave.setFloat64, slave.getFloat64) if fmi3 else (slave.setReal, slave.getReal)
    log, rows, k = FmuLog(), [], None
    times = [float(t) for t in table["time"]]

    def columns_so_far():
        got = np.asarray(rows, dtype=float).reshape(len(rows), len(outputs))
        return {"time": np.asarray(times[:len(rows)], dtype=float),
                **{name: got[:, j] for j, name in enumerate(outputs)}}

    try:
        start(slave, rated, log)
        pending = apply_start_values(slave, md, values, settable=settable_in_instantiated)
        enter_initialization(slave)
        apply_start_values(slave, md, pending, settable=settable_in_initialization_mode)
        set_reals(vrs, [float(table[name][0]) for name in names])
        slave.exitInitializationMode()
        rows.append(get_reals(read))
        for k in range(table.size - 1):
            set_reals(vrs, [float(table[name][k]) for name in names])
            before_step(slave, rated, k, slopes)
            slave.doStep(currentCommunicationPoint=times[k], communicationStepSize=times[k + 1] - times[k])
            if after_step:
                after_step(k)
            rows.append(get_reals(read))
        slave.terminate()
        slave.freeInstance()
    except FMICallException as error:
        slave.freeInstance()
        raise log.refused(str(fmu), None if k is None else times[k], columns_so_far(), error.status,
                          str(error)) from None
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)
    return columns_so_far()
