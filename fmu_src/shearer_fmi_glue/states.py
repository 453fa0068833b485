"""FMU states: the variable values in them, their checks, and their bytes (shearer_core.state_bytes, stamped with the build)."""
from __future__ import annotations

from pythonfmu.enums import Fmi2Status

from shearer_core import state_bytes
from shearer_core.state_bytes import BOOL, INT, TEXT, Floats, Record

from .access import fix_parameters
from .instances import _owner
from .table import Table


def values_state(slave) -> dict:
    """The variable values for an FMU state (deep copies)."""
    return {"real": list(slave._real), "other": dict(slave._other), "fixed": slave._fixed}


def values_schema(table: Table) -> Record:
    """What values_state gives: every variable's value (a float per value reference,
    the Boolean and String ones by value reference too) and the fixed flag."""
    kinds = {"Integer": INT, "Boolean": BOOL, "String": TEXT}
    return Record({"real": Floats(len(table.variables)),
                   "other": Record({i: kinds[v.type] for i, v in enumerate(table.variables) if v.type != "Real"}),
                   "fixed": BOOL})


def checked_values_state(slave, state) -> tuple:
    """(real, other, fixed) of values_state's dict (checked with the whole state, check_state)."""
    return list(state["real"]), dict(state["other"]), state["fixed"]


def restore_values(slave, real, other, fixed):
    """Apply checked_values_state's result (cannot fail)."""
    slave._real[:] = real
    slave._other = other
    fix_parameters(slave, fixed)
    slave._stale = not fixed


def check_state(slave, state):
    """The first thing each _set_fmu_state does: ValueError unless `state` is one
    the slave's _get_fmu_state or state_from_bytes gave (keys, types, lengths)."""
    if isinstance(state, RefusedState):
        raise ValueError(f"fmi2DeSerializeFMUstate refused its bytes: {state.reason}")
    state_bytes.check(state, slave._state_schema())


def state_refused(slave, error):
    """_set_fmu_state's answer to a state it cannot apply (having changed nothing)."""
    why = str(error) if isinstance(error, ValueError) else repr(error)
    slave.log(f"setting the FMU state failed, the instance is unchanged: {why}", Fmi2Status.error)


class RefusedState:
    """What fmi2DeSerializeFMUstate hands back for bytes it refused (pythonfmu needs
    an object): every fmi2SetFMUstate with it is refused, logged, and changes nothing."""

    def __init__(self, reason):
        self.reason = reason


def state_token(cls) -> str:
    """Which build of which FMU wrote a state: the slave's module and class. The build
    names the module by a digest of everything the FMU bundles (shearer_host.build),
    so another build, another FMU or other defaults give another token."""
    return f"{cls.__module__}.{cls.__qualname__}"


def state_to_bytes(cls, state) -> bytes:
    """fmi2SerializeFMUstate (and fmi2SerializedFMUstateSize): the state's data, in
    shearer_core.state_bytes' layout. Never raises (fmi2Fatal): a state that cannot be
    written (a RefusedState, or a bug) is logged and written as no bytes, which every
    fmi2DeSerializeFMUstate refuses."""
    try:
        return state_bytes.encode(state, state_token(cls))
    except Exception as error:
        why = state.reason if isinstance(state, RefusedState) else repr(error)
        _log_on_owner(cls, f"fmi2SerializeFMUstate: this state cannot be serialized ({why}); wrote 0 bytes")
        return b""


def state_from_bytes(cls, data: bytes):
    """fmi2DeSerializeFMUstate: the state the bytes hold, checked against the
    slave's schema, or a RefusedState. Never raises (that would be fmi2Fatal): a
    refusal is logged with fmi2Error status on the instance that called, when
    the class knows it (one_class_per_instance), and again by the fmi2SetFMUstate
    that is handed the RefusedState."""
    try:
        state = state_bytes.decode(data, state_token(cls))
        state_bytes.check(state, cls._state_schema())
        return state
    except Exception as error:
        why = str(error) if isinstance(error, ValueError) else f"internal error {error!r}"
    why = f"{why} ({len(data)} bytes)"
    _log_on_owner(cls, f"fmi2DeSerializeFMUstate: refused, {why}")
    return RefusedState(why)


def _log_on_owner(cls, message):
    """Log with fmi2Error status on the instance whose call this is, if known (_owner)."""
    try:
        owner = _owner(cls)
        if owner is not None:
            owner.log(message, Fmi2Status.error)
    except Exception:
        pass
