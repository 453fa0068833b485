"""The shearer's side of the hydraulic impedance port: where the cylinders' numbers refer to.

A fixed-step master hands a cylinder the shearer's strokes s_k, s_dot_k at t_k;
the cylinder steps to t_{k+1} = t_k + H holding s_dot_k and extrapolating the
stroke, and outputs F_cyl, K_cyl = dF/ds, C_cyl = dF/ds_dot for its state at
t_{k+1} and the point it extrapolated to,

    s_ref = s_k + H s_dot_k,   s_dot_ref = s_dot_k

(`hydraulics.CylinderStepper`). The shearer starts its next step at its own
s_{k+1}, s_dot_{k+1}, which differ from that point by O(H^2) and O(H). The
cylinder's linearization holds about s_ref, so the shearer, which remembers
what it handed over, applies it about that point:

    F = F_cyl + K_cyl (s - s_ref) + C_cyl (s_dot - s_dot_ref)

done here by moving the force to the step's start,
F_start = F_cyl + K_cyl (s_{k+1} - s_ref) + C_cyl (s_dot_{k+1} - s_dot_ref), and
letting the stepper apply F_start + K_cyl (s - s_{k+1}) + C_cyl (s_dot - s_dot_{k+1})
(its port, issue 14). For a linear law (mode 1, F = -(k s + c s_dot),
K = -k, C = -c) this is the law itself at every RK4 stage: the internal
cylinders to round-off, in any engine. K = C = 0 is the force-only port.
At initialization the cylinders evaluate at the strokes they were given, so
the first reference is the initial strokes.
"""
from __future__ import annotations

import math

from .stepper import MAX_INPUT, OUTPUT_NAMES

STROKES = ("s3", "s3_dot", "s4", "s4_dot")     # what cylinders 1 and 2 are handed, in this order
_STROKE_INDEX = tuple(OUTPUT_NAMES.index(name) for name in STROKES)


def strokes_of(outputs) -> list:
    """s3, s3_dot, s4, s4_dot (m, m/s) from a HeldInputStepper's output list."""
    return [outputs[i] for i in _STROKE_INDEX]


class PortReference:
    """The point each cylinder's F_cyl, K_cyl, C_cyl refers to (see the module docstring).

    strokes: s3, s3_dot, s4, s4_dot (m, m/s) handed to the cylinders at initialization.
    """

    def __init__(self, strokes):
        self.reference = [float(v) for v in strokes]   # s_ref1, s_dot_ref1, s_ref2, s_dot_ref2

    def forces_at_start(self, F_cyl, K_cyl, C_cyl, strokes) -> tuple:
        """F_cyl moved from the reference to the strokes at the step's start (N).

        Unusable inputs are passed through unchanged, so the stepper refuses them by name."""
        if not all(isinstance(v, (int, float)) and math.isfinite(v) and abs(v) <= MAX_INPUT
                   for v in (*F_cyl, *K_cyl, *C_cyl)):
            return tuple(F_cyl)
        r = self.reference
        return tuple(F_cyl[i] + K_cyl[i] * (strokes[2 * i] - r[2 * i])
                     + C_cyl[i] * (strokes[2 * i + 1] - r[2 * i + 1]) for i in range(2))

    def step(self, stepper, current_time, H, loads, F_cyl, K_cyl, C_cyl) -> None:
        """stepper.step with the port referred to the start; on success the reference moves on
        to where the cylinders, stepping with the strokes at the start, will evaluate."""
        strokes = strokes_of(stepper.outputs)
        stepper.step(current_time, H, loads, self.forces_at_start(F_cyl, K_cyl, C_cyl, strokes),
                     K_cyl, C_cyl)
        self.reference = [strokes[0] + H * strokes[1], strokes[1], strokes[2] + H * strokes[3], strokes[3]]
