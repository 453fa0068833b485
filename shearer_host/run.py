"""Run the CoalShearer FMU with fmpy, with shearer_core's arguments and names.

`simulate_fmu(params, loads, t_end, dt)` mirrors `shearer_core.simulate`: the
loads are sampled at the communication points and given to fmpy as an input
table (the FMU holds each sample over its step), and the result is a dict of
columns named like `SimulationResult.columns()`, 'time' first.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from shearer_core.interface import INITIAL_STATE, OUTPUTS
from shearer_core.loads import LOAD_COLUMNS
from shearer_core.params import ShearerParams
from shearer_core.simulation import sample_loads, stage_times

from .build import BUILD

DEFAULT_FMU = BUILD / "CoalShearer.fmu"
CYLINDER_INPUTS = ("F_cyl1", "F_cyl2")


def input_table(loads, t_end, dt) -> np.ndarray:
    """fmpy input: a structured array (time, f1..f4, F_cyl1, F_cyl2 = 0) at every
    communication point."""
    n_steps, _ = stage_times(t_end, dt)
    times = np.arange(n_steps + 1) * dt
    table = sample_loads(loads, times)
    names = LOAD_COLUMNS + CYLINDER_INPUTS
    signals = np.zeros(times.size, dtype=[("time", float)] + [(c, float) for c in names])
    signals["time"] = times
    for j, name in enumerate(LOAD_COLUMNS):
        signals[name] = table[:, j]
    return signals


def start_values(params: ShearerParams, x0=None, **extra) -> dict:
    """FMU start values for a parameter set, an initial state and extra parameters."""
    values = params.as_dict()
    if x0 is not None:
        values.update(zip(INITIAL_STATE, (float(v) for v in x0)))
    values.update(extra)
    return values


def simulate_fmu(params: ShearerParams, loads, t_end, dt, *, x0=None, fmu=DEFAULT_FMU,
                 rk4_max_step=None, **fmpy_options) -> dict:
    """Run the FMU from 0 to t_end with communication step dt; returns name -> array.

    rk4_max_step defaults to dt (one RK4 step per communication step, as the core).
    """
    import fmpy

    fmu = Path(fmu)
    if not fmu.exists():
        raise FileNotFoundError(f"{fmu} not found: build it with `make fmu`")
    outputs = [v.name for v in OUTPUTS] + list(LOAD_COLUMNS)
    result = fmpy.simulate_fmu(
        str(fmu), start_time=0.0, stop_time=t_end, output_interval=dt,
        start_values=start_values(params, x0, rk4_max_step=rk4_max_step or dt),
        input=input_table(loads, t_end, dt), output=outputs, **fmpy_options)
    return {name: np.asarray(result[name]) for name in result.dtype.names}
