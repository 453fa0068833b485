"""Variable get/set through the value-reference table, never raising; the refusals logged."""
from __future__ import annotations

import math

from pythonfmu.enums import Fmi2Status

from shearer_core.params import number_text

from .derivatives import reset_derivatives
from .threads import keep_thread_state

# A slave using these (the `slave` decorator) calls attach() in __init__, which
# sets _table (a Table), _real (a ctypes buffer of doubles indexed by vr, Real values only;
# written in place, never replaced: the shim reads it), _other
# ({vr: value} of the Boolean and String variables), _fixed (True once an
# initialization succeeded: parameters are then refused), _stale (outputs must
# follow the start values: set by any write while not fixed; kept in the ctypes int
# _fresh, which the shim reads before it answers an output from the buffer) and a method
# _update_provisional() that refreshes the output slots and clears _stale
# (no_provisional when outputs stay as they are until initialization).
# pythonfmu's C layer reads the returned list by index, len(vrs) items, and
# turns any exception into fmi2Fatal: so these never raise, a bad value
# reference is logged with fmi2Error status and answered with NaN / False / "".
# Hot path: hosts repeat the same vrs list every step; comparing it with the
# last list that passed the checks is one C-level comparison.


def is_stale(slave) -> bool:
    return not slave._fresh.value


def set_stale(slave, stale):
    slave._fresh.value = 0 if stale else 1


def fix_parameters(slave, fixed: bool):
    """After a successful initialization (True), or a restored state (its flag)."""
    slave._fixed, slave._write_ok = bool(fixed), None
    slave._stale = slave._stale and not fixed


def no_provisional(slave):
    slave._stale = False


def get_real(self, vrs):
    try:
        if self._stale and not self._table.outputs.isdisjoint(vrs):
            self._update_provisional()
        if vrs != self._read_ok:
            if len(vrs) == 1 and vrs[0] in self._reals:
                return [self._real[vrs[0]]]   # one variable a call (the FMI Compliance Checker's way)
            keep_thread_state()
            if not self._table.typed["Real"].issuperset(vrs):
                return _read_checked(self, vrs, "Real", math.nan)
            self._read_ok, first = vrs, vrs[0] if vrs else 0
            # consecutive references (all the outputs, say) are one slice of the buffer
            self._read_span = slice(first, first + len(vrs)) if vrs == list(range(first, first + len(vrs))) else None
        if self._read_span is not None:
            return self._real[self._read_span]
        real = self._real
        return [real[vr] for vr in vrs]
    except Exception as error:
        self.log(f"getReal failed: {error!r}", Fmi2Status.error)
        return [math.nan] * len(vrs)


def set_real(self, vrs, values):
    try:
        if vrs != self._write_ok:
            keep_thread_state()
            if not self._table.settable["Real", self._fixed].issuperset(vrs):
                return _write_checked(self, vrs, values, "Real")
            self._write_ok = vrs
        real = self._real
        for vr, value in zip(vrs, values):
            real[vr] = value
        if self._rated:   # a new value without a new derivative: its derivatives are zero
            reset_derivatives(self, vrs)
        if not self._fixed:
            self._stale = True
    except Exception as error:
        self.log(f"setReal failed: {error!r}; values {list(values)!r}", Fmi2Status.error)


def get_boolean(self, vrs):
    return _read_checked(self, vrs, "Boolean", False)


def set_boolean(self, vrs, values):
    _write_checked(self, vrs, values, "Boolean")


def get_string(self, vrs):
    return _read_checked(self, vrs, "String", "")


def set_string(self, vrs, values):
    _write_checked(self, vrs, values, "String")


def get_integer(self, vrs):
    return _read_checked(self, vrs, "Integer", 0)


def set_integer(self, vrs, values):
    _write_checked(self, vrs, values, "Integer")


_CONVERT = {"Real": float, "Boolean": bool, "String": str, "Integer": int}


def _read_checked(self, vrs, kind, bad):
    """The slow path of a get: every vr checked, the bad ones logged and answered with `bad`."""
    try:
        table = self._table
        wanted = table.typed.get(kind, frozenset())
        if self._stale and not table.outputs.isdisjoint(vrs):
            self._update_provisional()
        out = []
        for vr in vrs:
            if vr in wanted:
                out.append(_CONVERT[kind](self._real[vr] if kind == "Real" else self._other[vr]))
            else:
                self.log(f"get{kind}: {table.describe(vr)} is not a {kind} variable; answered {bad!r}",
                         Fmi2Status.error)
                out.append(bad)
        return out
    except Exception as error:
        self.log(f"get{kind} failed: {error!r}", Fmi2Status.error)
        return [bad] * len(vrs)


def _write_checked(self, vrs, values, kind):
    """The slow path of a set: every vr checked first (each refusal logged), then all stored or,
    if any was refused, none (docs/fmu.md: a refused call changes nothing, as the native FMUs)."""
    try:
        table = self._table
        allowed = table.settable.get((kind, self._fixed), frozenset())
        refused = False
        for vr, value in zip(vrs, values):
            if vr in allowed:
                continue
            refused = True
            if vr in table.parameters and vr in table.typed.get(kind, ()):
                self.log(f"parameter {table.variables[vr].name} is fixed after initialization; "
                         f"set to {_shown(kind, value)} ignored", Fmi2Status.error)
            elif vr in table.outputs:
                self.log(f"set{kind}: {table.describe(vr)} cannot be set; {value!r} ignored", Fmi2Status.error)
            else:
                self.log(f"set{kind}: {table.describe(vr)} is not a {kind} variable; {value!r} ignored",
                         Fmi2Status.error)
        if refused:
            return
        converted = [float(value) if kind == "Real" else _CONVERT[kind](value) for value in values]
        for vr, value in zip(vrs, converted):
            if kind == "Real":
                self._real[vr] = value
                if vr in self._rated:
                    reset_derivatives(self, (vr,))
            else:
                self._other[vr] = value
            self._stale = self._stale or not self._fixed
    except Exception as error:
        self.log(f"set{kind} failed: {error!r}", Fmi2Status.error)



def _shown(kind, value) -> str:
    """A value set by the host, as the native FMU's C writes it (params.number_text, true/false)."""
    if kind == "Real":
        return number_text(value)
    if kind == "Boolean":
        return "true" if value else "false"
    return repr(value)
