"""Execution backends for the generated kernel, the RK4 drivers and the one-call doStep.

`python`: the code in `_kernel.py`, `integrator.py` and `dostep.py` as it is, on lists.
`numba`: the same functions compiled with numba (when it is installed), on
numpy arrays. Both run the identical source, so they give the same numbers
to round-off. `get()` returns numba when available unless SHEARER_JIT=0.
(A third engine with the same doStep interface, the compiled C of
`_dostep.c`, is `shearer_core.compiled.CompiledDoStep`.)

The JIT cache lives in a per-user directory (SHEARER_CACHE_DIR, else
$XDG_CACHE_HOME/shearer-fmu, else ~/.cache/shearer-fmu), keyed by the content
of the source files rather than their location: an FMU is unpacked to a new
temporary folder by every host, and must not recompile each time. Entries
are per package name too: an FMU bundles this package as shearer_core_<digest>
(shearer_host.build), and numba's cached code refers to its module by name.
"""
from __future__ import annotations

import hashlib
import os
import types
from pathlib import Path

import numpy as np

from . import _kernel, dostep, integrator, model, trajectory_check
from .integrator import N_STATES

# The wiring and inlining below shape the compiled code too, so this file is in the key;
# model.py's bounds are compiled into dostep's state check as constants.
_OUR_PATHS = (Path(_kernel.__file__), Path(integrator.__file__), Path(dostep.__file__),
              Path(model.__file__), Path(trajectory_check.__file__), Path(__file__))
_OUR_FILES = {path.name for path in _OUR_PATHS}
_PACKAGE = __name__.rpartition(".")[0]      # shearer_core, or an FMU's shearer_core_<digest>
# The kernel's libm functions inlined into their callers (the rest are called): shearer_sincos's
# hot path, the reduction and the polynomials, a few percent of an RK4 step. shearer_sincos itself
# stays a call: inlined into the kernel's copies it gained nothing and compiled for minutes.
_INLINED_LIBM = ("libm_near_zero", "libm_kernel_sin", "libm_kernel_cos", "libm_quadrant", "libm_rem_pio2")


def _sources_digest() -> str:
    """One key for all compiled functions: a callee's code is compiled into its callers."""
    digest = hashlib.sha256()
    for path in _OUR_PATHS:
        digest.update(path.read_bytes())
    return digest.hexdigest()[:24]


def cache_dir() -> Path:
    if os.environ.get("SHEARER_CACHE_DIR"):
        return Path(os.environ["SHEARER_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "shearer-fmu"


class PythonBackend:
    """The kernel and drivers as plain Python on lists and tuples."""

    name = "python"
    accelerations_into = staticmethod(_kernel.accelerations_into)
    observables_into = staticmethod(_kernel.observables_into)
    port_strokes_into = staticmethod(_kernel.port_strokes_into)
    port_forces_into = staticmethod(_kernel.port_forces_into)
    advance_held = staticmethod(integrator.advance_held)
    integrate_into = staticmethod(integrator.integrate_into)
    observe_into = staticmethod(integrator.observe_into)
    do_step = staticmethod(dostep.do_step)
    outputs = staticmethod(dostep.outputs)
    first_refused = staticmethod(trajectory_check.first_refused)

    @staticmethod
    def vector(values):
        return [float(v) for v in values]

    def work(self):
        """Scratch for do_step and outputs."""
        return self.zeros(dostep.WORK_ROWS, dostep.WORK_COLS)

    @staticmethod
    def view(buffer, start, stop):
        """Doubles start..stop of a writable buffer (an FMU's ctypes variable buffer),
        same memory, as this engine indexes them."""
        return memoryview(buffer).cast("B").cast("d")[start:stop]

    def bind(self, x, inputs, derivatives, p, external, outputs, work, where):
        """step(H, n) -> status: do_step on these buffers (what a stepper calls per doStep)."""
        do_step = self.do_step
        return lambda H, n: do_step(x, H, n, inputs, derivatives, p, external, outputs, work, where)

    @staticmethod
    def index():
        """do_step's `where`: one integer."""
        return [0]

    @staticmethod
    def refused_state(work) -> list:
        """The state do_step refused (after STATE_REFUSED), as 10 floats."""
        return [float(v) for v in work[dostep.ROW_TRIAL][0:N_STATES]]

    @staticmethod
    def matrix(array):
        return np.asarray(array, dtype=float).tolist()

    @staticmethod
    def zeros(rows, cols=None):
        return [0.0] * rows if cols is None else [[0.0] * cols for _ in range(rows)]

    @staticmethod
    def params(values):
        return tuple(float(v) for v in values)

    tolist = staticmethod(list)   # a buffer's values as Python floats


class NumbaBackend(PythonBackend):
    """The same functions compiled by numba, on float64 numpy arrays."""

    name = "numba"

    def __init__(self, numba):
        _install_cache_locator()
        jit = numba.njit(cache=True, nogil=True)
        # The kernel and the small drivers are inlined at numba IR level into the
        # functions that call them, so their array views need no reference counting:
        # about half the time per RK4 step, same bits (bench/README.md has the measured
        # figures). rk4_step, holding four copies of the kernel, is compiled once and
        # called by both loops (integrate_into, advance_held): inlined there too it would
        # double the compile for no gain.
        inline = numba.njit(cache=True, nogil=True, inline="always")
        # The kernel's own sin and cos (numba resolves globals at compile time, so each
        # function is bound to its compiled callees, and the kernel to them)
        libm = {}
        for name in _kernel.LIBM_FUNCTIONS:
            how = inline if name in _INLINED_LIBM else jit
            libm[name] = _rebound(how, getattr(_kernel, name), **libm)
        acc = _rebound(inline, _kernel.accelerations_into, **libm)
        obs = _rebound(jit, _kernel.observables_into, **libm)
        strokes = _rebound(inline, _kernel.port_strokes_into, **libm)
        derivative = _rebound(inline, integrator.derivative_into, accelerations_into=acc)
        rk4 = _rebound(jit, integrator.rk4_step, derivative_into=derivative)
        self.libm = libm        # name -> compiled function (tests hold them to the Python's bits)
        self.accelerations_into = acc
        self.observables_into = obs
        self.port_strokes_into = strokes
        self.port_forces_into = _rebound(jit, _kernel.port_forces_into, **libm)
        held_rows = _rebound(inline, integrator.held_rows, port_strokes_into=strokes)
        self.advance_held = _rebound(jit, integrator.advance_held, rk4_step=rk4, held_rows=held_rows)
        self.integrate_into = _rebound(jit, integrator.integrate_into, rk4_step=rk4)
        self.observe_into = _rebound(jit, integrator.observe_into, observables_into=obs)
        forces = self.port_forces_into
        effective = inline(dostep._effective_params)
        coordinates_code, lengths_code = inline(dostep._coordinates_code), inline(dostep._lengths_code)
        state_code = _rebound(inline, dostep.state_code, observables_into=obs, _coordinates_code=coordinates_code,
                              _lengths_code=lengths_code)
        rated = _rebound(inline, dostep.derivatives_in_use)
        input_code = inline(dostep._input_code)
        start = _rebound(inline, dostep._start, _input_code=input_code, _effective_params=effective)
        finish = _rebound(inline, dostep._finish, state_code=state_code, port_forces_into=forces)
        self.do_step = _rebound(jit, dostep.do_step, advance_held=self.advance_held, _start=start, _finish=finish,
                                derivatives_in_use=rated)
        self.outputs = _rebound(jit, dostep.outputs, observables_into=obs, port_strokes_into=strokes,
                                port_forces_into=forces, _effective_params=effective)
        # simulate's check of every state: s1..s4 alone (state_lengths_into), inlined (no call or
        # views per row; bench/bench_targets.py has the time per row).
        lengths = _rebound(inline, _kernel.state_lengths_into, **libm)
        checked = _rebound(inline, dostep.checked_code, _coordinates_code=coordinates_code,
                           _lengths_code=lengths_code, state_lengths_into=lengths)
        self.first_refused = _rebound(jit, trajectory_check.first_refused, checked_code=checked,
                                      _effective_params=effective)

    @staticmethod
    def vector(values):
        return np.array(values, dtype=float)

    @staticmethod
    def matrix(array):
        return np.ascontiguousarray(array, dtype=float)

    @staticmethod
    def zeros(rows, cols=None):
        return np.zeros(rows if cols is None else (rows, cols))

    params = vector
    tolist = staticmethod(np.ndarray.tolist)

    @staticmethod
    def index():
        return np.zeros(1, dtype=np.int64)

    @staticmethod
    def view(buffer, start, stop):
        return np.frombuffer(buffer, dtype=np.float64)[start:stop]


def _rebound(jit, function, **globals_):
    """Compile `function` with some of its global names bound to compiled
    callees (numba resolves globals at compile time)."""
    namespace = dict(function.__globals__, **globals_)
    clone = types.FunctionType(function.__code__, namespace, function.__name__,
                               function.__defaults__, function.__closure__)
    clone.__qualname__, clone.__module__ = function.__qualname__, function.__module__
    return jit(clone)


def _install_cache_locator():
    """Make numba cache our functions under cache_dir(), keyed by file content."""
    try:
        from numba.core import caching
        base = (caching._SourceFileBackedLocatorMixin, caching._CacheLocator)
        registry = caching.CacheImpl._locator_classes
    except AttributeError:      # another numba layout: fall back to numba's own locators
        return
    # One locator per copy of this package: an FMU bundles it under a name of its
    # own (shearer_core_<digest>), and two builds in one process must each find
    # their own compiled code.
    here = Path(__file__).resolve().parent
    if any(getattr(cls, "_shearer", None) == here for cls in registry):
        return

    class ContentKeyedLocator(*base):
        _shearer = here

        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            digest = _sources_digest()
            # numba's cached code imports its module by name when loaded, so a copy
            # of this package under another name (an FMU's) needs entries of its own
            self._cache_path = str(cache_dir() / "numba" / _PACKAGE / f"{Path(py_file).stem}-{digest}")

        def get_cache_path(self):
            return self._cache_path

        @classmethod
        def from_function(cls, py_func, py_file):
            if Path(py_file).name not in _OUR_FILES or Path(py_file).resolve().parent != here:
                return None
            return super().from_function(py_func, py_file)

    registry.insert(0, ContentKeyedLocator)


_BACKENDS = {}


def get(name: str | None = None):
    """The backend called `name`, or the default: numba if importable and
    SHEARER_JIT is not 0, else python."""
    if name is None:
        name = "python" if os.environ.get("SHEARER_JIT", "1") == "0" else "numba"
    if name not in _BACKENDS:
        if name == "python":
            _BACKENDS[name] = PythonBackend()
        elif name == "numba":
            try:
                import numba
            except ImportError:
                return get("python")
            _BACKENDS[name] = NumbaBackend(numba)
        else:
            raise ValueError(f"unknown backend {name!r} (python or numba)")
    return _BACKENDS[name]
