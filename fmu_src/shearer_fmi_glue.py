"""pythonfmu glue shared by the project's FMUs (bundled into each FMU's resources).

pythonfmu 0.7 writes no units, min/max, UnitDefinitions or InitialUnknowns, so
`fmpy validate` fails on a plain build; `complete_model_description` adds them
at build time. `register` maps a table of `shearer_core.interface.Variable`
onto pythonfmu variables with getters and setters that never raise (an
exception escaping a slave method is fmi2Fatal and kills the instance).
"""
from __future__ import annotations

import math
import pickle
import warnings
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Variability, Real, String
from pythonfmu.enums import Fmi2Status

from shearer_core.stepper import StepError

# unit -> SI base-unit exponents (FMI 2.0 BaseUnit attributes) and an optional display unit.
_UNITS = {
    "m": {"m": 1}, "s": {"s": 1}, "kg": {"kg": 1}, "N": {"kg": 1, "m": 1, "s": -2},
    "N/m": {"kg": 1, "s": -2}, "N.s/m": {"kg": 1, "s": -1}, "kg/m2": {"kg": 1, "m": -2},
    "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2}, "J": {"kg": 1, "m": 2, "s": -2},
    "rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1}, "1/s": {"s": -1}, "Pa": {"kg": 1, "m": -1, "s": -2},
    "m3": {"m": 3}, "m3/s": {"m": 3, "s": -1}, "m2": {"m": 2},
}
_DISPLAY_UNITS = {"rad": ("deg", 180.0 / math.pi), "rad/s": ("deg/s", 180.0 / math.pi),
                  "Pa": ("bar", 1e-5)}
_CAUSALITY = {"input": Fmi2Causality.input, "output": Fmi2Causality.output,
              "parameter": Fmi2Causality.parameter}
_VARIABILITY = {"input": Fmi2Variability.continuous, "output": Fmi2Variability.continuous,
                "parameter": Fmi2Variability.fixed}


def register(slave, variables, get_value, set_value):
    """Register every Variable on the slave.

    get_value(name) -> current value; set_value(name, value) stores a value and
    must not raise (it logs instead). Outputs get no setter.
    """
    kinds = {"Real": Real, "Boolean": Boolean, "String": String}
    for var in variables:
        setter = None if var.causality == "output" else (lambda v, n=var.name: set_value(n, v))
        slave.register_variable(kinds[var.type](
            var.name, causality=_CAUSALITY[var.causality], variability=_VARIABILITY[var.causality],
            description=var.description, getter=lambda n=var.name: get_value(n), setter=setter))


def store(slave, name, value, fixed):
    """Keep a value the host set in slave._values; a fixed parameter set after
    initialization is refused with an error in the log (never an exception)."""
    if fixed:
        slave.log(f"parameter {name} is fixed after initialization; set to {value!r} ignored",
                  Fmi2Status.error)
    else:
        slave._values[name] = value


def provisional_outputs(slave, make_outputs, fallback):
    """Outputs of the current start values, for masters that read outputs (and pass
    them on to other FMUs) before exitInitializationMode. Cached on slave._values;
    `fallback` while the values are invalid (initialization will say why)."""
    key = tuple(slave._values.values())
    if slave._provisional[0] != key:
        try:
            outputs = make_outputs()
        except Exception:
            outputs = fallback
        slave._provisional = (key, outputs)
    return slave._provisional[1]


def collecting_warnings(make):
    """(make(), the text of every Python warning it raised): the slaves log them
    (PlausibilityWarning of a unit slip) instead of leaving them to the host's stderr."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = make()
    return result, [str(w.message) for w in caught]


def guarded_step(slave, initialized, advance, current_time) -> bool:
    """One doStep that never raises. Refused before (or after a failed)
    initialization; a StepError or any other exception from advance() is logged
    with fmi2Error status and answered with False (fmi2Discard). advance() must
    leave the state as it was when it fails."""
    try:
        if not initialized:
            slave.log(slave._init_error or "doStep called before initialization finished "
                      "(call exitInitializationMode first)", Fmi2Status.error)
            return False
        advance()
        return True
    except StepError as error:
        slave.log(str(error), Fmi2Status.error)
    except Exception as error:
        slave.log(f"doStep at t = {current_time!r} s failed: {error!r}; state unchanged", Fmi2Status.error)
    return False


def state_to_bytes(state) -> bytes:
    """fmi2SerializeFMUstate: the slaves' states are plain dicts and lists."""
    return pickle.dumps(state, protocol=4)


def state_from_bytes(data: bytes):
    """fmi2DeSerializeFMUstate. Bytes that are no state of ours give a dict that
    the slave's _set_fmu_state refuses (logged): an exception here is fmi2Fatal."""
    try:
        return pickle.loads(data)
    except Exception as error:
        return {"not_a_state": repr(error)}


def complete_model_description(root: Element, variables) -> Element:
    """Add UnitDefinitions, unit/displayUnit/min attributes and ModelStructure
    InitialUnknowns to the XML that pythonfmu's `Fmi2Slave.to_xml` made."""
    by_name = {v.name: v for v in variables}
    used = sorted({v.unit for v in variables if v.unit})
    unknown = [u for u in used if u not in _UNITS]
    if unknown:
        raise ValueError(f"no unit definition for {unknown}")
    definitions = Element("UnitDefinitions")
    for unit in used:
        node = SubElement(definitions, "Unit", name=unit)
        SubElement(node, "BaseUnit", {k: str(e) for k, e in _UNITS[unit].items()})
        if unit in _DISPLAY_UNITS:
            display, factor = _DISPLAY_UNITS[unit]
            SubElement(node, "DisplayUnit", name=display, factor=repr(factor))
    # FMI 2.0 element order: CoSimulation, UnitDefinitions, ..., ModelVariables.
    root.insert(list(root).index(root.find("CoSimulation")) + 1, definitions)

    outputs = []
    for index, scalar in enumerate(root.find("ModelVariables"), start=1):
        var = by_name[scalar.get("name")]
        typed = scalar.find("Real")
        if typed is not None and var.unit:
            typed.set("unit", var.unit)
            if var.unit in _DISPLAY_UNITS:
                typed.set("displayUnit", _DISPLAY_UNITS[var.unit][0])
            if var.min is not None:
                typed.set("min", repr(float(var.min)))
        if var.causality == "output":
            outputs.append(index)

    # Outputs are functions of the state only (updated by doStep and at
    # initialization), so none depends directly on an input.
    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    if outputs:
        out_node = SubElement(structure, "Outputs")
        init_node = SubElement(structure, "InitialUnknowns")
        for index in outputs:
            SubElement(out_node, "Unknown", index=str(index), dependencies="")
            SubElement(init_node, "Unknown", index=str(index))
    return root
