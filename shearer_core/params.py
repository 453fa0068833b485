"""Physical parameters of the double-drum shearer (SI units, angles in rad).

Defaults are the paper's Figure 6 case (Zhang, Yao, Zhang 2021, Section 3).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

# Field groups drive validation; every field belongs to exactly one group.
_POSITIVE = ("H", "L", "L1", "L2", "R1", "R2", "h", "R", "b1", "b2",
             "k1", "k2", "k3", "k4", "m1", "m2", "rho")
_NON_NEGATIVE = ("c1", "c2", "c3", "c4", "k5", "k6", "c5", "c6")
_ANGLES = ("alpha1", "alpha2")
_FREE = ("g",)

UNITS = {
    "H": "m", "L": "m", "L1": "m", "L2": "m", "R1": "m", "R2": "m",
    "h": "m", "R": "m", "alpha1": "rad", "alpha2": "rad", "b1": "m", "b2": "m",
    "k1": "N/m", "k2": "N/m", "k3": "N/m", "k4": "N/m",
    "c1": "N.s/m", "c2": "N.s/m", "c3": "N.s/m", "c4": "N.s/m",
    "k5": "N/m", "k6": "N/m", "c5": "N.s/m", "c6": "N.s/m",
    "m1": "kg", "m2": "kg", "rho": "kg/m2", "g": "m/s2",
}

DESCRIPTIONS = {
    "H": "machine body height", "L": "machine body length",
    "L1": "left rocker length (hinge to drum)", "L2": "right rocker length (hinge to drum)",
    "R1": "left hinge to cylinder attachment distance",
    "R2": "right hinge to cylinder attachment distance",
    "h": "walking unit free length", "R": "half distance between the walking units",
    "alpha1": "left rocker set angle above horizontal",
    "alpha2": "right rocker set angle above horizontal",
    "b1": "left cylinder length at phi1 = 0", "b2": "right cylinder length at phi2 = 0",
    "k1": "left walking unit stiffness", "k2": "right walking unit stiffness",
    "k3": "left hydraulic cylinder stiffness", "k4": "right hydraulic cylinder stiffness",
    "c1": "left walking unit damping", "c2": "right walking unit damping",
    "c3": "left hydraulic cylinder damping", "c4": "right hydraulic cylinder damping",
    "k5": "left traction (haulage) stiffness, horizontal at walking unit 1",
    "k6": "right traction (haulage) stiffness, horizontal at walking unit 2",
    "c5": "left traction damping, horizontal at walking unit 1",
    "c6": "right traction damping, horizontal at walking unit 2",
    "m1": "left drum (and rocker) mass", "m2": "right drum (and rocker) mass",
    "rho": "body areal density (the paper's m)", "g": "gravity (0: motion about static equilibrium)",
}

# Nothing physical for this machine is near these; beyond them a value is a typo
# or a unit slip (mm for m) and would only produce a meaningless simulation.
_ABSURD = {"m": 1e3, "N/m": 1e12, "N.s/m": 1e10, "kg": 1e7, "kg/m2": 1e6, "m/s2": 1e3}


@dataclass(frozen=True)
class ShearerParams:
    """Parameters of the 5-DOF shearer model; validated on construction.

    Lengths in m, angles in rad, stiffnesses k in N/m, dampings c in N s/m
    (k5, k6, c5, c6: the traction element, default 0 = the paper's model),
    drum masses m1, m2 in kg, rho in kg/m^2 (body mass M = rho L H), g in m/s^2.
    """

    H: float = 0.7
    L: float = 4.0
    L1: float = 1.5
    L2: float = 1.5
    R1: float = 0.5
    R2: float = 0.5
    h: float = 0.05
    R: float = 1.5
    alpha1: float = math.radians(60.0)
    alpha2: float = math.radians(30.0)
    b1: float = 0.3
    b2: float = 0.3
    k1: float = 5e6
    k2: float = 5e6
    k3: float = 2e6
    k4: float = 2e6
    c1: float = 1e4
    c2: float = 1e4
    c3: float = 1e3
    c4: float = 1e3
    # Traction element (model-spec.md "Traction element"; beyond the paper, 0 = the paper).
    k5: float = 0.0
    k6: float = 0.0
    c5: float = 0.0
    c6: float = 0.0
    m1: float = 200.0
    m2: float = 200.0
    rho: float = 1000.0
    g: float = 0.0

    def __post_init__(self):
        for message in validation_errors(self):
            raise ValueError(message)
        for name in field_names():   # plain floats, so numpy scalars and ints behave alike downstream
            object.__setattr__(self, name, float(getattr(self, name)))

    def replace(self, **changes) -> "ShearerParams":
        """A copy with some fields changed (validated again)."""
        unknown = set(changes) - set(field_names())
        if unknown:
            raise ValueError(f"unknown parameter(s): {', '.join(sorted(unknown))}")
        return dataclasses.replace(self, **changes)

    @property
    def M(self) -> float:
        """Body mass M = rho L H (kg)."""
        return self.rho * self.L * self.H

    @property
    def J(self) -> float:
        """Body rotational inertia about its centre, J = M (L^2 + H^2) / 12 (kg m^2)."""
        return self.M * (self.L ** 2 + self.H ** 2) / 12.0

    def as_tuple(self) -> tuple:
        """Values in `field_names()` order: the generated kernel's parameter vector."""
        return tuple(getattr(self, name) for name in field_names())

    def as_dict(self) -> dict:
        return {name: getattr(self, name) for name in field_names()}

    def mirrored(self) -> "ShearerParams":
        """The machine mirrored about its vertical centre line (left and right swapped)."""
        swap = {}
        for left, right in (("L1", "L2"), ("R1", "R2"), ("alpha1", "alpha2"), ("b1", "b2"),
                            ("k1", "k2"), ("k3", "k4"), ("c1", "c2"), ("c3", "c4"),
                            ("k5", "k6"), ("c5", "c6"), ("m1", "m2")):
            swap[left], swap[right] = getattr(self, right), getattr(self, left)
        return self.replace(**swap)


def field_names() -> tuple:
    """Parameter names in the order the generated kernel expects them."""
    return tuple(f.name for f in dataclasses.fields(ShearerParams))


def validation_errors(params) -> list:
    """Every problem with a parameter set, each message naming the field and value.

    Works on anything with the fields as attributes, so hosts can check values
    before constructing a `ShearerParams`.
    """
    errors = []
    for name in field_names():
        value = getattr(params, name)
        try:   # numpy scalars are numbers; float() would take True and "0.7", a caller's mistake
            if isinstance(value, (bool, str, bytes)):
                raise TypeError
            value = float(value)
        except (TypeError, ValueError):
            errors.append(f"parameter {name} = {value!r} is not a number")
            continue
        if not math.isfinite(value):
            errors.append(f"parameter {name} = {value!r} is not finite")
        elif name in _POSITIVE and value <= 0.0:
            errors.append(f"parameter {name} = {value!r} must be > 0 ({DESCRIPTIONS[name]})")
        elif name in _NON_NEGATIVE and value < 0.0:
            errors.append(f"parameter {name} = {value!r} must be >= 0 ({DESCRIPTIONS[name]})")
        elif name in _ANGLES and not -math.pi / 2 <= value <= math.pi / 2:
            errors.append(f"parameter {name} = {value!r} rad must be in [-pi/2, pi/2]")
        elif name not in _ANGLES and abs(value) > _ABSURD[UNITS[name]]:
            errors.append(f"parameter {name} = {value!r} {UNITS[name]} is beyond any "
                          f"physical value (|{name}| <= {_ABSURD[UNITS[name]]:g})")
    return errors


assert set(_POSITIVE + _NON_NEGATIVE + _ANGLES + _FREE) == set(field_names())
