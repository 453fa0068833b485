"""pythonfmu glue shared by the project's FMUs (bundled into each FMU's resources).

(pythonfmu's modelDescription.xml lacks units, min, exact start values and
InitialUnknowns: shearer_host.build completes it after the build, with the
code that writes the native FMU's.) `register` maps a table of `shearer_core.interface.Variable` onto
pythonfmu variables with getters and setters that never raise (an
exception escaping a slave method is fmi2Fatal and kills the instance).
"""
from __future__ import annotations

import pickle
import warnings

from pythonfmu import Boolean, Fmi2Causality, Fmi2Variability, Real, String
from pythonfmu.enums import Fmi2Status

from shearer_core.interface import VARIABILITY
from shearer_core.stepper import StepError

_CAUSALITY = {"input": Fmi2Causality.input, "output": Fmi2Causality.output,
              "parameter": Fmi2Causality.parameter}
_VARIABILITY = {causality: Fmi2Variability[name] for causality, name in VARIABILITY.items()}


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
