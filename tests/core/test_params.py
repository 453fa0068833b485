"""Parameter validation: every bad value is refused with a message naming the field and value."""
from __future__ import annotations

import dataclasses
import math
import re
from types import SimpleNamespace

import pytest

from shearer_core import ShearerParams
from shearer_core.params import field_names, number_text, validation_errors

DEFAULTS = ShearerParams()
ANGLES = ("alpha1", "alpha2")
DAMPINGS = ("c1", "c2", "c3", "c4", "k5", "k6", "c5", "c6")   # >= 0 (k5, k6 too: 0 = no traction)
SIGNED = ("g",)
POSITIVE = tuple(n for n in field_names() if n not in ANGLES + DAMPINGS + SIGNED)
LENGTHS = ("H", "L", "L1", "L2", "R1", "R2", "h", "R", "b1", "b2")
# Magnitudes far beyond anything physical for each kind of field (SI).
ABSURD = {"k": 1e13, "c": 1e11, "m": 1e8, "rho": 1e7, "g": 1e4}


def absurd_value(name):
    return ABSURD.get(name, ABSURD.get(name[0], 1e4))   # lengths: 10 km


def bad_values(name):
    """(value, why) pairs that must be refused for this field."""
    cases = [(math.nan, "nan"), (math.inf, "inf"), (-math.inf, "-inf"), ("abc", "text"),
             ("0.7", "numeric text"), (None, "None"), ([1.0], "list"), (True, "bool"),
             (False, "bool")]
    if name in POSITIVE:
        cases += [(0.0, "zero"), (-1e-3, "negative"), (-abs(getattr(DEFAULTS, name)), "negative")]
    if name in LENGTHS:   # no length of the machine is near a micrometre; 1e-300 m divides to inf
        cases += [(1e-300, "tiny"), (math.nextafter(1e-6, 0.0), "below a micrometre")]
    if name in DAMPINGS:
        cases += [(-1e-9, "negative"), (-10.0, "negative")]
    if name in ANGLES:
        cases += [(math.pi / 2 + 1e-9, "above pi/2"), (-math.pi / 2 - 1e-9, "below -pi/2"),
                  (math.radians(120), "above pi/2"), (3 * math.pi, "far outside")]
    else:
        cases += [(absurd_value(name), "absurd")]
    if name in SIGNED:
        cases += [(-absurd_value(name), "absurd")]
    return cases


BAD = [(name, value, why) for name in field_names() for value, why in bad_values(name)]


def names_field_and_value(message, name, value):
    shown = number_text(value) if isinstance(value, float) else repr(value)   # how messages write numbers
    return re.search(rf"\b{re.escape(name)}\b", message) and shown in message


@pytest.mark.parametrize("name, value, why", BAD, ids=[f"{n}-{w}" for n, _, w in BAD])
def test_bad_field_is_refused_naming_field_and_value(name, value, why):
    with pytest.raises(ValueError) as refused:
        ShearerParams(**{name: value})
    assert names_field_and_value(str(refused.value), name, value), str(refused.value)


@pytest.mark.parametrize("name, value, why", BAD, ids=[f"{n}-{w}" for n, _, w in BAD])
def test_replace_validates_again(name, value, why):
    with pytest.raises(ValueError) as refused:
        DEFAULTS.replace(**{name: value})
    assert names_field_and_value(str(refused.value), name, value), str(refused.value)


def test_every_field_is_covered_by_a_validation_group():
    assert set(POSITIVE + ANGLES + DAMPINGS + SIGNED) == set(field_names())
    assert len(field_names()) == 28


@pytest.mark.parametrize("changes", [
    {"alpha1": math.pi / 2}, {"alpha2": -math.pi / 2}, {"alpha1": 0.0},
    {"c1": 0.0, "c2": 0.0, "c3": 0.0, "c4": 0.0}, {"g": 9.81}, {"g": -9.81}, {"g": 0.0},
    {"H": 1e-6}, {"h": 1e-6}, {"k3": 1e11}, {"rho": 1}, {"k5": 0.0, "k6": 1e8, "c5": 0.0, "c6": 2e5},
])
@pytest.mark.filterwarnings("ignore::shearer_core.params.PlausibilityWarning")   # tests/test_plausibility.py
def test_edge_values_inside_the_bounds_are_accepted(changes):
    params = DEFAULTS.replace(**changes)
    for name, value in changes.items():
        assert getattr(params, name) == value and type(getattr(params, name)) is float


def test_replace_rejects_unknown_fields_by_name():
    with pytest.raises(ValueError, match=r"\bHx\b"):
        DEFAULTS.replace(Hx=0.7)
    with pytest.raises(ValueError, match=r"\bM\b"):
        DEFAULTS.replace(M=100.0)   # derived, not a parameter


def test_parameters_are_immutable():
    with pytest.raises(dataclasses.FrozenInstanceError):
        DEFAULTS.H = 1.0


def test_validation_errors_lists_every_problem_of_a_candidate():
    candidate = SimpleNamespace(**DEFAULTS.as_dict())
    candidate.k1, candidate.c3, candidate.alpha2 = -1.0, -2.0, 2.0
    errors = validation_errors(candidate)
    assert len(errors) == 3
    for name, message in zip(("alpha2", "c3", "k1"), sorted(errors, key=lambda m: m.split()[1])):
        assert re.search(rf"\b{name}\b", message)
    assert validation_errors(DEFAULTS) == []


def test_defaults_are_the_papers_figure6_case():
    expected = dict(H=0.7, L=4.0, L1=1.5, L2=1.5, R1=0.5, R2=0.5, h=0.05, R=1.5,
                    alpha1=math.radians(60), alpha2=math.radians(30), b1=0.3, b2=0.3,
                    k1=5e6, k2=5e6, k3=2e6, k4=2e6, c1=1e4, c2=1e4, c3=1e3, c4=1e3,
                    k5=0.0, k6=0.0, c5=0.0, c6=0.0,   # no traction element: the paper's model
                    m1=200.0, m2=200.0, rho=1000.0, g=0.0)
    assert DEFAULTS.as_dict() == pytest.approx(expected, rel=1e-15)
    assert list(DEFAULTS.as_dict()) == list(expected)   # the kernel's parameter order (CONTRACT.md)


def test_body_mass_and_inertia_follow_the_spec():
    params = ShearerParams(H=0.5, L=3.0, rho=800.0)
    assert params.M == pytest.approx(800.0 * 3.0 * 0.5, rel=1e-15)
    assert params.J == pytest.approx(1200.0 * (9.0 + 0.25) / 12, rel=1e-15)


def test_mirroring_swaps_left_and_right_and_is_an_involution():
    params = ShearerParams(L1=1.4, R2=0.45, alpha1=0.9, b2=0.33, k1=4e6, k4=2.4e6, c2=9e3,
                           c3=800.0, m1=210.0, h=0.06, R=1.4, k5=1e8, c6=2e5)
    image = params.mirrored()
    for left, right in (("L1", "L2"), ("R1", "R2"), ("alpha1", "alpha2"), ("b1", "b2"),
                        ("k1", "k2"), ("k3", "k4"), ("c1", "c2"), ("c3", "c4"),
                        ("k5", "k6"), ("c5", "c6"), ("m1", "m2")):
        assert (getattr(image, left), getattr(image, right)) == (getattr(params, right),
                                                                 getattr(params, left))
    for shared in ("H", "L", "h", "R", "rho", "g"):
        assert getattr(image, shared) == getattr(params, shared)
    assert image.mirrored() == params
