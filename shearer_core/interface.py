"""The CoalShearer FMU's variables as data: name, causality, unit, meaning.

Pure data, no FMI library: the FMU (fmu_src), the docs table and the tests all
read this one list, so a variable is named and described in one place.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .model import COORDINATES, ELEMENT_FORCES, OBSERVABLES, RATES
from .params import DESCRIPTIONS, UNITS, ShearerParams, _NON_NEGATIVE, _POSITIVE
from .stepper import OUTPUT_NAMES


@dataclass(frozen=True)
class Variable:
    name: str
    causality: str            # "input", "output" or "parameter"
    unit: str
    description: str
    start: float | bool | None = None
    min: float | None = None  # strict bounds (e.g. > 0) are checked at initialization
    type: str = "Real"        # "Real" or "Boolean"


_COORDINATE_UNITS = {"u": "m", "w": "m", "theta": "rad", "phi1": "rad", "phi2": "rad"}
_COORDINATE_MEANING = {
    "u": "horizontal displacement of the body centre",
    "w": "vertical displacement of the body centre",
    "theta": "body rotation (counter-clockwise)",
    "phi1": "left rocker deflection (positive raises the drum)",
    "phi2": "right rocker deflection (positive raises the drum)",
}
_RATE_UNIT = {"m": "m/s", "rad": "rad/s"}
_OBSERVABLE_META = {
    "s1": ("m", "left walking unit deformation"),
    "s2": ("m", "right walking unit deformation"),
    "s3": ("m", "left cylinder deformation (stroke deviation)"),
    "s4": ("m", "right cylinder deformation (stroke deviation)"),
    "s1_dot": ("m/s", "rate of s1"), "s2_dot": ("m/s", "rate of s2"),
    "s3_dot": ("m/s", "rate of s3 (stroke rate)"), "s4_dot": ("m/s", "rate of s4 (stroke rate)"),
    "drum1_x": ("m", "left drum horizontal displacement from rest"),
    "drum1_y": ("m", "left drum vertical displacement from rest"),
    "drum2_x": ("m", "right drum horizontal displacement from rest"),
    "drum2_y": ("m", "right drum vertical displacement from rest"),
    "drum1_vx": ("m/s", "left drum horizontal velocity"),
    "drum1_vy": ("m/s", "left drum vertical velocity"),
    "drum2_vx": ("m/s", "right drum horizontal velocity"),
    "drum2_vy": ("m/s", "right drum vertical velocity"),
    "E_kin": ("J", "kinetic energy T"),
    "E_pot": ("J", "potential energy U (springs, and gravity if g != 0)"),
}
_FORCE_MEANING = {
    "F_walk1": "left walking unit force k1 s1 + c1 s1_dot (tension positive)",
    "F_walk2": "right walking unit force k2 s2 + c2 s2_dot (tension positive)",
    "F_hyd1": "left cylinder force, tension positive: k3 s3 + c3 s3_dot, or -F_cyl1 with external hydraulics",
    "F_hyd2": "right cylinder force, tension positive: k4 s4 + c4 s4_dot, or -F_cyl2 with external hydraulics",
}
# Variable.causality -> FMI variability: inputs and outputs vary, parameters are fixed.
VARIABILITY = {"input": "continuous", "output": "continuous", "parameter": "fixed"}
INITIAL_STATE = tuple(f"{n}0" if n in ("u", "w", "theta") else f"{n}_0" for n in COORDINATES) + \
    tuple(f"{n}0" for n in RATES)


def _inputs():
    loads = [("f1", "horizontal load on the left drum"), ("f2", "vertical load on the left drum"),
             ("f3", "horizontal load on the right drum"), ("f4", "vertical load on the right drum")]
    cylinders = [("F_cyl1", "left cylinder force, pushing it longer (used when external_hydraulics)"),
                 ("F_cyl2", "right cylinder force, pushing it longer (used when external_hydraulics)")]
    return [Variable(n, "input", "N", d, 0.0) for n, d in loads + cylinders]


def _outputs():
    out = [Variable(n, "output", _COORDINATE_UNITS[n], _COORDINATE_MEANING[n]) for n in COORDINATES]
    out += [Variable(r, "output", _RATE_UNIT[_COORDINATE_UNITS[n]], f"rate of {n}")
            for n, r in zip(COORDINATES, RATES)]
    out += [Variable(n, "output", "N", _FORCE_MEANING[n]) if n in ELEMENT_FORCES
            else Variable(n, "output", *_OBSERVABLE_META[n]) for n in OBSERVABLES]
    return out


def _parameters():
    defaults = ShearerParams()
    params = []
    for name, value in defaults.as_dict().items():
        lower = 0.0 if name in _POSITIVE or name in _NON_NEGATIVE else (
            -math.pi / 2 if name.startswith("alpha") else None)
        params.append(Variable(name, "parameter", UNITS[name], DESCRIPTIONS[name], value, lower))
    units = [_COORDINATE_UNITS[n] for n in COORDINATES]
    units += [_RATE_UNIT[u] for u in units]
    for name, unit, coordinate in zip(INITIAL_STATE, units, COORDINATES + RATES):
        params.append(Variable(name, "parameter", unit, f"initial value of {coordinate}", 0.0))
    params.append(Variable("rk4_max_step", "parameter", "s",
                           "largest RK4 substep; a doStep of length H runs ceil(H / rk4_max_step) "
                           "equal substeps with the inputs held", 1e-3, 0.0))
    params.append(Variable("external_hydraulics", "parameter", "",
                           "true: the cylinders' k3, c3, k4, c4 are replaced by the inputs F_cyl1, F_cyl2",
                           False, type="Boolean"))
    return params


INPUTS = _inputs()
OUTPUTS = _outputs()
assert tuple(v.name for v in OUTPUTS) == OUTPUT_NAMES   # the order the stepper fills them in
PARAMETERS = _parameters()
VARIABLES = INPUTS + OUTPUTS + PARAMETERS
ANGLE_NAMES = frozenset(v.name for v in VARIABLES if v.unit in ("rad", "rad/s"))
# What both CoalShearer FMUs (pythonfmu and native) declare about themselves.
MODEL_NAME = "CoalShearer"
AUTHOR = "shearer-fmu"
MODEL_DESCRIPTION = ("5-DOF nonlinear multibody model of a double-drum coal shearer "
                     "(Zhang, Yao, Zhang 2021), classical RK4 with held inputs")
DEFAULT_EXPERIMENT = {"start_time": 0.0, "stop_time": 30.0, "step_size": 1e-3}   # s


def markdown_table(variables=VARIABLES) -> str:
    """A variable table for the docs (docs/fmu.md, docs/cosimulation.md; kept in sync by tests)."""
    lines = ["| name | causality | unit | start | meaning |", "| --- | --- | --- | --- | --- |"]
    for v in variables:
        if v.start is None:
            start = ""
        elif v.type == "Boolean":
            start = str(v.start).lower()
        elif v.type == "String":
            start = f'"{v.start}"'
        else:
            start = f"{v.start:.6g}"
        lines.append(f"| `{v.name}` | {v.causality} | {v.unit or '-'} | {start} | {v.description} |")
    return "\n".join(lines)


def markdown_summary(variables=VARIABLES) -> str:
    """Every variable name with its unit, grouped by causality (the README's list)."""
    lines = []
    for causality, title in (("input", "Inputs"), ("output", "Outputs"), ("parameter", "Parameters")):
        names = [f"`{v.name}` ({v.unit})" if v.unit else f"`{v.name}`"
                 for v in variables if v.causality == causality]
        lines.append(f"- **{title}**: " + ", ".join(names) + ".")
    return "\n".join(lines)
