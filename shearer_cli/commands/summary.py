"""A short text summary of a run (used by `shearer run` and `shearer demo`)."""
from __future__ import annotations

import numpy as np

from shearer_core.model import COORDINATES

UNITS = {"u": "m", "w": "m", "theta": "rad", "phi1": "rad", "phi2": "rad"}


def print_summary(columns, steady_from=20.0):
    """Peak |x| over the run, and mean and half peak-to-peak after `steady_from` s."""
    t = np.asarray(columns["time"])
    window = t >= (steady_from if steady_from < t[-1] else t[-1] / 2)
    print(f"{'coordinate':>10} {'max |x|':>12} {'centre':>12} {'amplitude':>12}  "
          f"(centre and amplitude over t >= {t[window][0]:g} s)")
    for name in COORDINATES:
        x = np.asarray(columns[name])
        steady = x[window]
        print(f"{name:>10} {np.max(np.abs(x)):12.5g} {steady.mean():12.5g} "
              f"{(steady.max() - steady.min()) / 2:12.5g}  {UNITS[name]}")
