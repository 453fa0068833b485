"""One Python thread state per host thread (keep_thread_state)."""
from __future__ import annotations

import ctypes
import threading

# pythonfmu's C++ layer wraps every fmi2 call in PyGILState_Ensure/Release. On a
# host thread that Python did not create (a C host's, libcosim's workers), Ensure
# finds no thread state, so it creates one, and Release destroys it again: every
# fmi2GetReal paid a thread state's set-up and tear-down (its frame stack is an
# mmap'd chunk: an mmap/munmap pair per call). One more Ensure of our own, taken
# once per thread state while pythonfmu holds the GIL for us, keeps its counter
# above zero: pythonfmu's Release then only hands the GIL back, and the thread
# keeps one thread state for its life, as a Python-created thread does. The
# threading.local lives in the thread state itself, so a state that was destroyed
# (before this ran on it) is pinned anew. Pinned at instantiation, by every doStep
# and on the checked paths of get_real/set_real; not on their fast paths (a call
# costs ~0.1-0.3 us more with the check), so a thread that only ever reads single
# variables or repeats one list is not pinned, while one that steps is. (The same
# pin in a C shim in front of pythonfmu could also drop it when the thread ends;
# from Python it stays until the interpreter finalizes: one small thread state per
# host thread that called in.)
_pinned = threading.local()
_ENSURE = getattr(ctypes.pythonapi, "PyGILState_Ensure", None)   # ctypes.PyDLL: called with the GIL held


def keep_thread_state():
    """Pin this thread's Python thread state: once per thread state, never raising
    (without the pin a C host is only slower)."""
    if not getattr(_pinned, "done", False):
        _pinned.done = True
        try:
            _ENSURE()
        except Exception:
            pass
