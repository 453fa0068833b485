"""The slave's life cycle: start time, initialization (notes, failure) and the guarded doStep."""
from __future__ import annotations

from pythonfmu.enums import Fmi2Status

from shearer_core.params import noting
from shearer_core.stepper import StepError

from .threads import keep_thread_state


def remember_start_time(slave, start_time, stop_time=None, tolerance=None):
    """setup_experiment of a slave whose steppers start at _start_time (s)."""
    slave._start_time = float(start_time)


def logging_notes(slave, make):
    """make(), each plausibility note of the parameters it built logged with
    fmi2Warning status (a unit slip at exitInitializationMode: accepted, but said).
    The notes are collected in this call's own context (shearer_core.params.noting),
    never through the process-wide warnings machinery: instances on other host
    threads, at the same moment, keep theirs."""
    result, notes = noting(make)
    for note in notes:
        slave.log(note, Fmi2Status.warning)
    return result


def quietly(make):
    """make() with its plausibility notes dropped: provisional outputs and restored
    states rebuild what exitInitializationMode built, whose notes were logged then."""
    return noting(make)[0]


def initialization_failed(slave, message):
    """Log why exitInitializationMode failed and keep it in _init_error, which
    every refused doStep repeats (guarded_step)."""
    slave._init_error = message
    slave.log(message, Fmi2Status.error)


def guarded_step(slave, advance, current_time, step_size) -> bool:
    """One doStep that never raises: advance(current_time, step_size), or None
    before (or after a failed) initialization, which refuses the step. A
    StepError (a step refused, state kept) is logged with fmi2Discard status,
    any other exception from advance() with fmi2Error; both are answered with
    False. The linux64 shim (fmu_src/shim) returns the worst status logged:
    fmi2Discard, or fmi2Error. advance() must leave the state as it was when it
    fails."""
    try:
        keep_thread_state()
        if advance is None:
            slave.log(slave._init_error or "doStep called before initialization finished "
                      "(call exitInitializationMode first)", Fmi2Status.error)
            return False
        advance(current_time, step_size)
        return True
    except StepError as error:
        slave.log(str(error), Fmi2Status.discard)
    except Exception as error:
        slave.log(f"doStep at t = {current_time!r} s failed: {error!r}; state unchanged", Fmi2Status.error)
    return False
