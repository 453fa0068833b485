"""Variables of the co-simulation FMUs, CuttingLoad and HydraulicCylinder, as data.

Like `interface` for CoalShearer: the FMUs (fmu_src), docs/cosimulation.md and
the tests read these lists. Defaults come from the physics classes
(`loads.HarmonicLoads`, `hydraulics.SpringDamper`, `hydraulics.Chamber`).
"""
from __future__ import annotations

from dataclasses import fields

from .hydraulics import UNITS as CYLINDER_UNITS, Chamber, SpringDamper
from .interface import Variable
from .loads import LOAD_COLUMNS, HarmonicLoads

_LOAD_MEANING = ("horizontal load on the left drum", "vertical load on the left drum",
                 "horizontal load on the right drum", "vertical load on the right drum")


def _cutting_load():
    harmonic = HarmonicLoads()
    out = [Variable(name, "output", "N", f"{meaning}, f{i}(t) at the communication point t")
           for i, (name, meaning) in enumerate(zip(LOAD_COLUMNS, _LOAD_MEANING), start=1)]
    groups = (("F0", "N", "mean load F0_{i} of f{i} (Eq. 8)"),
              ("F", "N", "amplitude F_{i} of f{i} (Eq. 8)"),
              ("omega", "rad/s", "angular frequency omega_{i} of f{i} (Eq. 8)"),
              ("beta", "rad", "phase beta_{i} of f{i} (Eq. 8)"))
    for attribute, unit, text in groups:
        for i, value in enumerate(getattr(harmonic, attribute), start=1):
            out.append(Variable(f"{attribute}_{i}", "parameter", unit, text.format(i=i), value))
    out.append(Variable("trace_file", "parameter", "",
                        "load-trace CSV played instead of Eq. 8 (time, f1..f4; comma, semicolon or tab separated, "
                        "optional units row s/ms, N/kN; see docs/cosimulation.md); absolute or relative "
                        "to the host's working directory; empty: Eq. 8", "", type="String"))
    out.append(Variable("trace_columns", "parameter", "",
                        "the trace file's names for time and f1..f4 where they differ, "
                        "e.g. f1=Fx_left;f2=Fy_left (case-insensitive); empty: time,f1,f2,f3,f4",
                        "", type="String"))
    return out


def _hydraulic_cylinder():
    spring, chamber = SpringDamper(), Chamber()
    out = [Variable("s", "input", "m", "stroke deviation (positive: longer than at rest), e.g. shearer.s3", 0.0),
           Variable("s_dot", "input", "m/s", "stroke rate, e.g. shearer.s3_dot", 0.0),
           Variable("F_cyl", "output", "N",
                    "force along the cylinder, positive pushing it longer, at the communication point"),
           Variable("p", "output", "Pa", "chamber pressure (mode 2); p_s in mode 1"),
           Variable("pressure_dynamics", "parameter", "",
                    "false: mode 1, F_cyl = -(k s + c s_dot); true: mode 2, the oil chamber", False,
                    type="Boolean")]
    meaning = {
        "k": "mode 1 stiffness (paper: k3, k4)",
        "c": "mode 1 damping (paper: c3, c4)",
        "A": "mode 2 piston area",
        "V0": "mode 2 chamber volume at s = 0 (hoses and accumulator included)",
        "beta_e": "mode 2 effective bulk modulus",
        "p_s": "mode 2 supply pressure, the static equilibrium pressure",
        "lambda_s": "mode 2 supply rate beta_e G / V0 of the orifice (0: closed chamber)",
        "c_v": "mode 2 viscous friction",
    }
    for law in (spring, chamber):
        for f in fields(law):
            out.append(Variable(f.name, "parameter", CYLINDER_UNITS[f.name], meaning[f.name],
                                getattr(law, f.name), 0.0))
    out.append(Variable("rk4_max_step", "parameter", "s",
                        "largest RK4 substep of the mode 2 chamber state", 1e-3, 0.0))
    return out


CUTTING_LOAD = _cutting_load()
HYDRAULIC_CYLINDER = _hydraulic_cylinder()
