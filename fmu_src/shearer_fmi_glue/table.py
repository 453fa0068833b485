"""The value-reference table of one FMU's variables, and their registration with pythonfmu.

A `Table` of `shearer_core.interface.Variable` gives each variable its value
reference (its position); `register` declares them to pythonfmu (for the model
description). The slave's get_real/set_real/... read and write through the table
(access.py).
"""
from __future__ import annotations

from pythonfmu import Boolean, Fmi2Causality, Fmi2Variability, Integer, Real, String

from shearer_core import shim_handover
from shearer_core.interface import VARIABILITY

# which reads the shim may answer from the buffer: shearer_core.shim_handover's table, as fmi2_shim.c's
_READ_NO, _READ_ALWAYS, _READ_FRESH = (shim_handover.READ[name] for name in ("READ_NO", "READ_ALWAYS", "READ_FRESH"))
_CAUSALITY = {"input": Fmi2Causality.input, "output": Fmi2Causality.output,
              "parameter": Fmi2Causality.parameter}
_VARIABILITY = {causality: Fmi2Variability[name] for causality, name in VARIABILITY.items()}


class Table:
    """The value references of one FMU's variables: vr = position in `variables`
    (shearer_core.interface), as pythonfmu numbers them when registered in order."""

    def __init__(self, variables, fmu_name):
        self.variables = tuple(variables)
        self.fmu_name = fmu_name
        self.vr = {v.name: i for i, v in enumerate(self.variables)}
        chosen = lambda test: frozenset(i for i, v in enumerate(self.variables) if test(v))
        self.outputs = chosen(lambda v: v.causality == "output")
        self.parameters = chosen(lambda v: v.causality == "parameter")
        self.typed = {kind: chosen(lambda v, kind=kind: v.type == kind)
                      for kind in ("Real", "Integer", "Boolean", "String")}
        # what a host may set: inputs and parameters, only inputs once the parameters are fixed
        self.settable = {(kind, fixed): vrs - self.outputs - (self.parameters if fixed else frozenset())
                         for kind, vrs in self.typed.items() for fixed in (False, True)}
        # per vr, which reads the shim may answer from the buffer (fmi2_shim.c READ_*): get_real's
        # own rule: outputs only while not stale, every other Real always, nothing else ever
        self.readable = bytes(_READ_FRESH if i in self.outputs else _READ_ALWAYS if i in self.typed["Real"]
                              else _READ_NO for i in range(len(self.variables)))

    def start_values(self):
        """(real, other): a buffer indexed by vr holding every Real's start (0.0 in the
        other slots and for outputs), and {vr: start} of the Boolean and String variables."""
        real = [float(v.start) if v.type == "Real" and v.start is not None else 0.0 for v in self.variables]
        other = {i: v.start for i, v in enumerate(self.variables) if v.type != "Real"}
        return real, other

    def values(self, real, other) -> dict:
        """{name: value} of every input and parameter, from a buffer and the non-Real values."""
        return {v.name: other[i] if v.type != "Real" else real[i]
                for i, v in enumerate(self.variables) if v.causality != "output"}

    def describe(self, vr) -> str:
        if isinstance(vr, int) and 0 <= vr < len(self.variables):
            v = self.variables[vr]
            return f"{v.causality} {v.name} (value reference {vr}, {v.type})"
        return f"value reference {vr!r} (not a variable of {self.fmu_name})"


def register(slave, table: Table):
    """Register every variable of the table on the slave, for pythonfmu's to_xml
    (names, causality, value references by position). Values are read and written
    through the table (access.py), not through per-variable getters."""
    kinds = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}
    for var in table.variables:
        slave.register_variable(kinds[var.type](
            var.name, causality=_CAUSALITY[var.causality], variability=_VARIABILITY[var.causality],
            description=var.description, getter=_never, setter=None if var.causality == "output" else _never))


def _never(*_):   # pythonfmu's own get_real etc. are overridden: the table is the only way in
    raise AssertionError("variables are accessed through the value-reference table")
