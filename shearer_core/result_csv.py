"""A run's columns as CSV, and back: the one format `shearer run` and `shearer demo` write.

The header carries each column's unit in brackets, `"time [s]","u [m]",...,"f1 [N]"`,
the header-units form `trace_csv` reads (so a written run reads back as a load trace:
its time and f1..f4 columns, in s and N). Every value is written with 17 significant
digits, which read back to the same float (IEEE 754 double), so a run read back is its
run bit for bit.

Units: the FMUs' variables' (`interface`: the CoalShearer's inputs and outputs, the
CuttingLoad's torque outputs), time in s.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .interface import CUTTING_LOAD, INPUTS, OUTPUTS
from .trace_csv import TIME, _rows, _split_unit

UNITS = {TIME: "s", **{v.name: v.unit for v in CUTTING_LOAD if v.causality == "output"},
         **{v.name: v.unit for v in OUTPUTS + INPUTS}}


def header(names) -> str:
    """The quoted header with units: `"time [s]","u [m]"`; a name without a known unit
    is a ValueError (a column the tool cannot say the unit of is not written)."""
    unknown = [name for name in names if not UNITS.get(name)]
    if unknown:
        raise ValueError(f"no unit known for column(s) {', '.join(unknown)} (shearer_core.interface)")
    return ",".join(f'"{name} [{UNITS[name]}]"' for name in names)


def write_columns(path, columns: dict) -> None:
    """Write name -> array (one row per output time, 'time' first) to path, making its folder
    if it is missing (`result.to_csv("out/core_case.csv")` from any directory)."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    names = list(columns)
    table = np.column_stack([np.asarray(columns[name], dtype=float) for name in names])
    np.savetxt(path, table, delimiter=",", header=header(names), comments="", fmt="%.17g")


def read_columns(path) -> dict:
    """What write_columns wrote: name -> float array, the header's units dropped."""
    with open(path, newline="") as stream:
        text = stream.read()
    (_, cells), *body = _rows(text)
    names = [_split_unit(cell)[0] for cell in cells]
    values = np.array([[float(x) for x in row] for _, row in body], dtype=float).reshape(len(body), len(names))
    return {name: values[:, j] for j, name in enumerate(names)}
