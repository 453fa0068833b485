"""Drum load sources: callables `loads(t) -> (4,)` in N, (f1, f2, f3, f4).

f1, f2 act on the left drum (world x, y), f3, f4 on the right drum. Both
sources accept an array of times too and then return shape (N, 4), which the
integrator uses to evaluate all stage times in one call.

Both also give their time derivatives, `loads.derivative(t, order)` (N/s^order,
same shapes): what a load FMU answers to fmi2GetRealOutputDerivatives and a
master hands on with fmi2SetRealInputDerivatives, so that the receiver
extrapolates f + f' tau (+ f'' tau^2 / 2) over a step instead of holding f.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import trace_csv
from .dostep import TIME_TOLERANCE, time_matches
from .trace_csv import LOAD_COLUMNS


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
        """f(t) (N): shape (4,) for a scalar t, t.shape + (4,) for an array.

        Each distinct (F0_i, F_i, omega_i, beta_i) is evaluated once, in place on one
        column's buffer: the same operations in the same order as F0 + F sin(omega t + beta)
        over the outer product, so the same bits, with half the sin calls for the paper's
        loads (f1 = f3, f2 = f4) and no (N, 4) temporaries."""
        t = np.asarray(t, dtype=float)
        out = np.empty(t.shape + (4,))
        first = {}   # the bits of (F0_i, F_i, omega_i, beta_i) -> the column that holds them (0.0 is not -0.0)
        for i, (F0, F, omega, beta) in enumerate(zip(self.F0, self.F, self.omega, self.beta)):
            key = tuple(map(float.hex, (F0, F, omega, beta)))
            if key in first:
                out[..., i] = out[..., first[key]]
                continue
            first[key] = i
            wave = np.multiply(t, omega, out=np.empty(t.shape))
            wave += beta
            np.sin(wave, out=wave)
            wave *= F
            wave += F0
            out[..., i] = wave
        return out

    def derivative(self, t, order=1):
        """d^order f / dt^order at t, exactly (N/s^order): F omega^order times sin, cos,
        -sin, -cos of (omega t + beta) for order = 0, 1, 2, 3 mod 4 (order 0: f itself)."""
        order = _order(order)
        if order == 0:
            return self(t)
        t = np.asarray(t, dtype=float)
        F, omega, beta = (np.array(getattr(self, n)) for n in ("F", "omega", "beta"))
        phase = np.multiply.outer(t, omega) + beta
        wave = np.sin(phase) if order % 2 == 0 else np.cos(phase)
        sign = -1.0 if order % 4 >= 2 else 1.0
        return sign * F * omega ** order * wave


class TraceLoads:
    """A recorded load trace, linearly interpolated in time (np.interp: the
    piecewise-linear interpolant through the samples).

    Outside the recorded time range it raises ValueError, unless `hold=True`,
    which holds the first and last samples. A time within dostep.time_matches of
    an end is inside (`covers`): a last step's k H that rounds to an ulp past the
    last sample (30.000000000000004 for 30) is the end, as a doStep's time is.

    Its derivatives (`derivative`) are the interpolant's: order 1 the slope of
    the segment ahead of t, order 2 and higher zero. At a knot, where the
    interpolant has a kink, the slope is the right-hand one, the segment that
    starts there: a step from a communication point on a knot extrapolates
    along the segment it runs over. A t within dostep.TIME_TOLERANCE (relative,
    absolute below 1 s) of a knot counts as on it, so a communication point
    k H that rounds just below a recorded time still takes the segment ahead.
    Before the first sample and from the last on, the held value's slope (0);
    without `hold`, the last sample ends the last segment, which gives its slope.
    """

    def __init__(self, time, loads, *, hold=False, source="trace"):
        time = np.asarray(time, dtype=float)
        loads = np.asarray(loads, dtype=float)
        if time.ndim != 1 or time.size < 2:
            raise ValueError(f"{source}: a load trace needs at least two samples")
        if loads.shape != (time.size, 4):
            raise ValueError(f"{source}: loads must have shape ({time.size}, 4), got {loads.shape}")
        # plain floats print as 0.5, not np.float64(0.5)
        trace_csv.check_samples(time.tolist(), loads.tolist(), source,
                                [f"row {i}" for i in range(1, time.size + 1)])
        self.time, self.loads, self.hold, self.source = time, loads, hold, source

    @classmethod
    def from_csv(cls, path, *, hold=False, columns=None):
        """Read a trace CSV as data loggers write it (`shearer_core.trace_csv`): header
        `time,f1,f2,f3,f4` (or other names through `columns={"f1": "Fx_left", ...}`),
        `,` `;` or tab separated, optional units row (s/ms, N/kN). A file that is not
        such a trace raises ValueError naming the file, line, column and what was expected."""
        trace = trace_csv.read_trace(path, columns)
        return cls(trace.time, trace.loads, hold=hold, source=trace.source)

    def covers(self, t) -> bool:
        """Whether t (s) is within the recorded range, its ends within the time
        tolerance a doStep's time has (dostep.time_matches): no more, no less."""
        first, last = float(self.time[0]), float(self.time[-1])
        return first <= t <= last or time_matches(t, first) or time_matches(t, last)

    def __call__(self, t):
        t_arr = np.asarray(t, dtype=float)
        if not self.hold:
            low, high = float(np.min(t_arr)), float(np.max(t_arr))
            if not (self.covers(low) and self.covers(high)):
                bad = low if not self.covers(low) else high
                first, last = float(self.time[0]), float(self.time[-1])
                raise ValueError(f"{self.source}: t = {bad!r} s is outside the recorded range "
                                 f"[{first!r}, {last!r}] s (use hold=True to hold the ends)")
        columns = [np.interp(t_arr, self.time, self.loads[:, j]) for j in range(4)]
        return np.stack(columns, axis=-1)

    def derivative(self, t, order=1):
        """d^order f / dt^order of the interpolant at t (N/s^order; see the class
        docstring): order 0 is f itself, 1 the slope of the segment ahead, 2+ zero."""
        order = _order(order)
        if order == 0:
            return self(t)
        t_arr = np.asarray(t, dtype=float)
        self(t_arr)   # the same range check as the values
        if order > 1:
            return np.zeros(t_arr.shape + (4,))
        time = self.time
        slopes = np.diff(self.loads, axis=0) / np.diff(time)[:, None]          # (n - 1, 4)
        if not self.hold:
            slopes = np.vstack([slopes, slopes[-1:]])   # the last sample ends the last segment
        # segment i runs from time[i]: the last knot at or just above t (within tolerance)
        ahead = t_arr + TIME_TOLERANCE * np.maximum(1.0, np.abs(t_arr))
        segment = np.searchsorted(time, ahead, side="right") - 1
        inside = (segment >= 0) & (segment < slopes.shape[0])
        out = np.zeros(t_arr.shape + (4,))
        out[inside] = slopes[segment[inside]]
        return out


def _order(order) -> int:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 0:
        raise ValueError(f"derivative order {order!r} must be an integer >= 0")
    return int(order)


# Writes fmpy's CSV input format (header time,f1,f2,f3,f4, full precision).
write_trace_csv = trace_csv.write_fmpy_csv
