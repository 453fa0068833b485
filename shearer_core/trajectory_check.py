"""The doStep's state check (dostep.check_state) over the rows of a trajectory: `simulate`'s guard.

Plain Python on indexable rows, as dostep; shearer_core.backend compiles it with numba
(the check inlined), so a chunk of rows is one call, and a row costs s1..s4's evaluation
(dostep.checked_code) and the bounds.
"""
from __future__ import annotations

from .dostep import ROW_OBS, ROW_PARAMS, _effective_params, checked_code


def first_refused(states, start, stop, p, work, where):
    """The index of the first of states[start:stop] (rows of 10: q then qd) that check_state
    refuses, with where[0] = the failed check (an index in dostep.STATE_CHECKS); -1 if none.
    p: the parameters as given (the cylinders internal, as simulate runs them); work: dostep's.
    check_state's work, with the effective parameters taken once for all rows."""
    q = work[ROW_PARAMS]
    _effective_params(p, False, q)
    lengths = work[ROW_OBS]
    for k in range(start, stop):
        code = checked_code(states[k], q, lengths)
        if code >= 0:
            where[0] = code
            return k
    return -1
