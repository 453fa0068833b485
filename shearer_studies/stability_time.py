"""Time-domain confirmation of the regenerative boundary (docs/cutting.md, "Stability of the cut"):
the closed cutting loop (`shearer_core.cutting_loop`, through `simulate`) at a cutting_resistance on
either side of the critical one, and the growth or decay of a drum's vibration envelope.

A run that leaves the model's bounds ends with a SimulationError; its kept rows (.partial) are
the run, and `CutRun.stopped_at` says when it stopped.

The drives' reaction torques act on the arms (simulate_cutting's arm_torques=True), as in the
linear system they confirm (shearer_studies.stability); arm_torques=False runs the loop without
them, against that system without them.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shearer_core.cutting import PickLoads
from shearer_core.params import ShearerParams
from shearer_core.cutting_loop import simulate_cutting
from shearer_core.simulation import SimulationError, observe

WINDOW = 1.0        # s: the envelope's window (4.4 to 5.4 cycles of a 27 to 34 rad/s chatter)
SETTLE = 3.0        # s: windows before this are the start's transient (the step onto the loads)


@dataclass(frozen=True)
class CutRun:
    """One closed-loop run: t (s) and the drum displacement `drum` (m) about its linear trend per window
    (vibration), the windows' centres (s) and envelopes (m: std of the detrended displacement times
    sqrt 2, a sine's amplitude), growth_rate (1/s: slope of ln envelope over the windows after SETTLE),
    stopped_at (s: when the run left the model's bounds, or None), message (the error's, or "")."""

    cutting_resistance: float
    ratio: float
    drum: str
    t: np.ndarray
    vibration: np.ndarray
    window_times: np.ndarray
    envelope: np.ndarray
    growth_rate: float
    stopped_at: float | None
    message: str


def envelope(t, y, window=WINDOW) -> tuple:
    """(centres, envelope, detrended): y about its linear trend in each whole window of t, and the
    envelope sqrt 2 std per window."""
    centres, sizes, detrended = [], [], np.full(len(y), np.nan)
    for start in np.arange(t[0], t[-1] - window + 1e-9, window):
        inside = (t >= start) & (t < start + window)
        fit = np.polyfit(t[inside], y[inside], 1)
        detrended[inside] = y[inside] - np.polyval(fit, t[inside])
        centres.append(start + window / 2)
        sizes.append(np.sqrt(2.0) * np.std(detrended[inside]))
    return np.array(centres), np.array(sizes), detrended


def growth_rate(centres, sizes, settle=SETTLE) -> float:
    """The least-squares slope (1/s) of ln(envelope) over the windows centred after settle."""
    keep = centres > settle
    if keep.sum() < 2:
        raise ValueError(f"need two envelope windows after t = {settle} s, got {int(keep.sum())}")
    return float(np.polyfit(centres[keep], np.log(sizes[keep]), 1)[0])


def cut_run(params: ShearerParams, picks: PickLoads, critical, ratio, t_end, dt=1e-3, every=5,
            drum="drum1_y", window=WINDOW, settle=SETTLE, arm_torques=True) -> CutRun:
    """The closed loop from rest at cutting_resistance = ratio * critical (N/m), to t_end (s), and the
    envelope of `drum` (an observable) over windows (s) after settle (s); arm_torques: the drives'
    reaction on the arms."""
    value = ratio * critical
    stopped_at, message = None, ""
    try:
        result = simulate_cutting(params, picks.replace(cutting_resistance=value), t_end, dt, every=every,
                                  arm_torques=arm_torques)
    except SimulationError as error:      # the rows before the refused state are the run
        result, stopped_at, message = error.partial, error.time, str(error)
    y = observe(np.hstack([result.q, result.qd]), params)[drum]
    centres, sizes, detrended = envelope(result.t, y, window)
    return CutRun(value, ratio, drum, result.t, detrended, centres, sizes, growth_rate(centres, sizes, settle),
                  stopped_at, message)
