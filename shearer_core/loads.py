"""Drum load sources: callables `loads(t) -> (4,)` in N, (f1, f2, f3, f4).

f1, f2 act on the left drum (world x, y), f3, f4 on the right drum. Both
sources accept an array of times too and then return shape (N, 4), which the
integrator uses to evaluate all stage times in one call.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

LOAD_COLUMNS = ("f1", "f2", "f3", "f4")


def _four(values, name):
    array = np.asarray(values, dtype=float).reshape(-1)
    if array.shape != (4,):
        raise ValueError(f"{name} must have 4 values (one per load f1..f4), got {array.size}")
    for i, value in enumerate(array, start=1):
        if not math.isfinite(value):
            raise ValueError(f"{name}[{i}] (load f{i}) = {value!r} is not finite")
    return tuple(float(v) for v in array)


@dataclass(frozen=True)
class HarmonicLoads:
    """The paper's Eq. 8: f_i(t) = F0_i + F_i sin(omega_i t + beta_i).

    F0, F in N, omega in rad/s, beta in rad; defaults are the paper's Figure 6 case.
    """

    F0: tuple = (800.0, 800.0, 800.0, 800.0)
    F: tuple = (500.0, 500.0, 500.0, 500.0)
    omega: tuple = (6.0, 6.0, 6.0, 6.0)
    beta: tuple = (0.0, math.pi / 2, 0.0, math.pi / 2)

    def __post_init__(self):
        for name in ("F0", "F", "omega", "beta"):
            object.__setattr__(self, name, _four(getattr(self, name), name))

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        F0, F, omega, beta = (np.array(getattr(self, n)) for n in ("F0", "F", "omega", "beta"))
        return F0 + F * np.sin(np.multiply.outer(t, omega) + beta)


class TraceLoads:
    """A recorded load trace, linearly interpolated in time.

    Outside the recorded time range it raises ValueError, unless `hold=True`,
    which holds the first and last samples.
    """

    def __init__(self, time, loads, *, hold=False, source="trace", _row_numbers=None):
        time = np.asarray(time, dtype=float)
        loads = np.asarray(loads, dtype=float)
        if time.ndim != 1 or time.size < 2:
            raise ValueError(f"{source}: a load trace needs at least two samples")
        if loads.shape != (time.size, 4):
            raise ValueError(f"{source}: loads must have shape ({time.size}, 4), got {loads.shape}")
        rows = range(1, time.size + 1) if _row_numbers is None else _row_numbers
        _check_rows(time, loads, source, rows)
        self.time, self.loads, self.hold, self.source = time, loads, hold, source

    @classmethod
    def from_csv(cls, path, *, hold=False):
        """Read a CSV with header `time,f1,f2,f3,f4` (fmpy's input format; quotes allowed)."""
        path = Path(path)
        with path.open(newline="") as stream:
            reader = csv.reader(stream)
            # Keep each row's line number in the file: blank lines are skipped, not renumbered.
            numbered = [(reader.line_num, row) for row in reader if row]
        if not numbered:
            raise ValueError(f"{path}: empty load trace")
        line_numbers, rows = zip(*numbered)
        header = [name.strip() for name in rows[0]]
        missing = [c for c in ("time",) + LOAD_COLUMNS if c not in header]
        if missing:
            raise ValueError(f"{path}: header {header} lacks column(s) {', '.join(missing)}")
        columns = [header.index(c) for c in ("time",) + LOAD_COLUMNS]
        table = np.empty((len(rows) - 1, 5))
        for index, (number, row) in enumerate(zip(line_numbers[1:], rows[1:])):
            try:
                table[index] = [float(row[i]) for i in columns]
            except (ValueError, IndexError):
                raise ValueError(f"{path}: row {number} is not {len(header)} numbers: {row}") from None
        # Data rows are reported by their line number in the file.
        return cls(table[:, 0], table[:, 1:], hold=hold, source=str(path),
                   _row_numbers=line_numbers[1:])

    def __call__(self, t):
        t_arr = np.asarray(t, dtype=float)
        if not self.hold:
            low, high = float(np.min(t_arr)), float(np.max(t_arr))
            if low < self.time[0] or high > self.time[-1]:
                bad = low if low < self.time[0] else high
                first, last = float(self.time[0]), float(self.time[-1])
                raise ValueError(f"{self.source}: t = {bad!r} s is outside the recorded range "
                                 f"[{first!r}, {last!r}] s (use hold=True to hold the ends)")
        columns = [np.interp(t_arr, self.time, self.loads[:, j]) for j in range(4)]
        return np.stack(columns, axis=-1)


def _check_rows(time, loads, source, row_numbers):
    time, loads = time.tolist(), loads.tolist()   # plain floats print as 0.5, not np.float64(0.5)
    for i, row in enumerate(row_numbers):
        if not math.isfinite(time[i]):
            raise ValueError(f"{source}: row {row}: time = {time[i]!r} is not finite")
        for j in range(4):
            if not math.isfinite(loads[i][j]):
                raise ValueError(f"{source}: row {row}: {LOAD_COLUMNS[j]} = {loads[i][j]!r} is not finite")
        if i and time[i] <= time[i - 1]:
            raise ValueError(f"{source}: row {row}: time {time[i]!r} does not increase "
                             f"(previous {time[i - 1]!r}); time must be strictly increasing")


def write_trace_csv(path, time, loads):
    """Write a trace in fmpy's CSV input format (header "time","f1",...,"f4")."""
    table = np.column_stack([np.asarray(time, dtype=float), np.asarray(loads, dtype=float)])
    header = ",".join(f'"{c}"' for c in ("time",) + LOAD_COLUMNS)
    np.savetxt(path, table, delimiter=",", header=header, comments="", fmt="%.10g")
