"""The compiled C doStep (`_dostep.c`, generated): build it, load it with ctypes, call it.

    from shearer_core import compiled
    library = compiled.build(directory)            # cc -O2 -fPIC -shared ... _dostep.c -lm
    engine = compiled.load(library)                # a CompiledDoStep
    stepper = HeldInputStepper(params, x0, max_step, backend=engine)   # one C call per doStep

`build(directory, cc=None, name=None) -> Path` compiles the committed
`shearer_core/_dostep.c` (with `_dostep.h` beside it) into a shared library
in `directory` (`.so`; `.dylib` on macOS) for this machine with CFLAGS: IEEE_FLAGS
(-O2, no -ffast-math, and -ffp-contract=off so that no compiler fuses a*b + c
into one rounding: the bits are Python's), which the FMU builds for other
platforms use too (shearer_host.toolchain). cc: the compiler, an executable or a
command list such as ["zig", "cc"] (default `compiler()`: $CC, cc, gcc or clang); raises CompilerUnavailable
when there is none, RuntimeError with the compiler's output when it fails.

`load(path) -> CompiledDoStep` (OSError if the library cannot be loaded).
A CompiledDoStep has the doStep interface of the `shearer_core.backend`
engines, on ctypes buffers it makes itself:

- `view(buffer, start, stop)`: a ctypes array over part of a buffer (the FMU's);
- `bind(x, inputs, derivatives, p, external, outputs, work, where) -> step(H, n) -> int`:
  do_step on fixed buffers, for a caller that steps many times (the FMU);
- `do_step(x, H, n, inputs, derivatives, p, external, outputs, work, where) -> int` and
  `outputs(x, inputs, p, external, out, work)`: `shearer_do_step` and
  `shearer_outputs` of `_dostep.h`, with the meaning of `shearer_core.dostep`
  (statuses dostep.OK, INPUT_NOT_FINITE, INPUT_TOO_LARGE, STATE_REFUSED,
  DERIVATIVE_NOT_FINITE, DERIVATIVE_TOO_LARGE; derivatives None: C's NULL, held).
  `outputs` takes `work` as the others do (None: a buffer of its own);
- buffers: `vector(values)`, `zeros(n)`, `params(values)` (ctypes double
  arrays), `work()` (WORK_SIZE doubles), `index()` (one C long), `tolist(buffer)`,
  `refused_state(work)` (the state do_step refused, 10 floats);
- `name = "c"`, `path` (the library).

Standard library and shearer_core only (no numba, no compiler needed to load).
"""
from __future__ import annotations

import ctypes
import os
import shutil
import sys
from pathlib import Path

from . import dostep
from .integrator import N_STATES

SOURCE = Path(__file__).with_name("_dostep.c")
HEADER = Path(__file__).with_name("_dostep.h")
API = ("shearer_do_step", "shearer_do_step_sourced", "shearer_outputs")   # _dostep.h's functions: all that a
# library of it exports
IEEE_FLAGS = ("-O2", "-ffp-contract=off")
CFLAGS = (*IEEE_FLAGS, "-fPIC", "-shared")


class CompilerUnavailable(RuntimeError):
    """No C compiler on this machine."""


def compiler() -> str | None:
    """The C compiler to use: $CC, else cc, gcc or clang on PATH; None if there is none."""
    for name in filter(None, (os.environ.get("CC"), "cc", "gcc", "clang")):
        path = shutil.which(name)
        if path:
            return path
    return None


def library_suffix() -> str:
    return ".dylib" if sys.platform == "darwin" else ".so"


def compile_shared(source: Path, library: Path, cc=None, include=()) -> Path:
    """cc CFLAGS -o library source -lm; returns library. Shared with the benchmark C build.
    cc: an executable, or a command as a list (["zig", "cc"])."""
    import subprocess   # here, not at the top: an FMU loading a library never compiles

    cc = cc or compiler()
    if cc is None:
        raise CompilerUnavailable("no C compiler found (set CC, or install cc/gcc/clang)")
    command = [*([cc] if isinstance(cc, (str, os.PathLike)) else cc), *CFLAGS,
               *(f"-I{path}" for path in include), "-o", str(library), str(source), "-lm"]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{done.stderr[-4000:]}")
    return library


def build(directory, cc=None, name: str = "shearer_dostep") -> Path:
    """Compile _dostep.c into directory/name + suffix; returns the library's path."""
    cc = cc or compiler()
    if cc is None:
        raise CompilerUnavailable("no C compiler found (set CC, or install cc/gcc/clang)")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    return compile_shared(SOURCE, directory / f"{name}{library_suffix()}", cc, include=[SOURCE.parent])


class CompiledDoStep:
    """The doStep engine of a library made by `build` (see the module docstring)."""

    name = "c"

    def __init__(self, library):
        lib = ctypes.CDLL(str(library))
        double_p, long_p = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_long)
        self._do_step = lib.shearer_do_step
        self._do_step.argtypes = [double_p, ctypes.c_double, ctypes.c_long, double_p, double_p, double_p,
                                  ctypes.c_int, double_p, double_p, long_p]
        self._do_step.restype = ctypes.c_int
        self._outputs = lib.shearer_outputs
        self._outputs.argtypes = [double_p, double_p, double_p, ctypes.c_int, double_p, double_p]
        self._outputs.restype = None
        self._lib, self.path = lib, Path(library)

    def do_step(self, x, H, n, inputs, derivatives, p, external, outputs, work, where) -> int:
        return self._do_step(x, H, n, inputs, derivatives, p, 1 if external else 0, outputs, work, where)

    # shearer_stage_source: int (*)(void *env, double tau, double *stage, long *where)
    STAGE_SOURCE = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double,
                                    ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_long))

    def do_step_sourced(self, x, H, n, inputs, source, p, external, outputs, work, where) -> int:
        """shearer_do_step_sourced with a Python source(tau, stage, where) -> status (as
        dostep.do_step_sourced's); its exceptions end the step with SOURCE_ENDED."""
        def call(env, tau, stage, where_):
            try:
                return int(source(tau, stage, where_))
            except Exception:   # an exception cannot cross the C frames
                return dostep.SOURCE_ENDED
        callback = self.STAGE_SOURCE(call)
        function = self._lib.shearer_do_step_sourced
        function.restype = ctypes.c_int
        return function(x, ctypes.c_double(H), ctypes.c_long(n), inputs, callback, None, p,
                        ctypes.c_int(1 if external else 0), outputs, work, where)

    def outputs(self, x, inputs, p, external, out, work=None) -> None:
        self._outputs(x, inputs, p, 1 if external else 0, out, self.work() if work is None else work)

    @staticmethod
    def view(buffer, start, stop):
        """Doubles start..stop of a writable buffer (an FMU's ctypes variable buffer) as a
        ctypes array over the same memory."""
        size = ctypes.sizeof(ctypes.c_double)
        return (ctypes.c_double * (stop - start)).from_buffer(buffer, start * size)

    def bind(self, x, inputs, derivatives, p, external, outputs, work, where):
        """step(H, n) -> status: do_step on these buffers (ctypes arrays of this
        engine), their arguments converted once. ctypes' conversion through
        argtypes at every call costs more than the step itself (about 4 us of 9
        arguments, against 1 us passing ready ctypes objects to a function
        without argtypes); H and n are converted only when they change."""
        sizes = ((x, N_STATES), (inputs, dostep.N_INPUTS), (derivatives, dostep.N_DERIVATIVES),
                 (p, dostep.N_PARAMS), (outputs, dostep.N_OUTPUTS), (work, dostep.WORK_SIZE))
        for buffer, size in sizes:   # unchecked from here on: C would read or write past a short buffer
            if not (isinstance(buffer, ctypes.Array) and buffer._type_ is ctypes.c_double and len(buffer) >= size):
                raise TypeError(f"do_step needs a ctypes array of >= {size} doubles, not {buffer!r}")
        if not (isinstance(where, ctypes.Array) and where._type_ is ctypes.c_long and len(where) >= 1):
            raise TypeError(f"do_step's where must be a ctypes array of 1 long, not {where!r}")
        raw = self._lib["shearer_do_step"]   # a function object of its own, without argtypes
        raw.restype = ctypes.c_int
        flag, last = ctypes.c_int(1 if external else 0), [None, None, None, None]

        def step(H, n):
            if H != last[0]:
                last[0], last[1] = H, ctypes.c_double(H)
            if n != last[2]:
                last[2], last[3] = n, ctypes.c_long(n)
            return raw(x, last[1], last[3], inputs, derivatives, p, flag, outputs, work, where)
        return step

    @staticmethod
    def vector(values):
        values = [float(v) for v in values]
        return (ctypes.c_double * len(values))(*values)

    @staticmethod
    def zeros(n):
        return (ctypes.c_double * n)()

    params = vector

    @staticmethod
    def work():
        return (ctypes.c_double * dostep.WORK_SIZE)()

    @staticmethod
    def index():
        return (ctypes.c_long * 1)()

    @staticmethod
    def tolist(buffer) -> list:
        return buffer[:]

    @staticmethod
    def refused_state(work) -> list:
        start = dostep.ROW_TRIAL * dostep.WORK_COLS
        return work[start:start + dostep.N_STATES]


def load(library) -> CompiledDoStep:
    """The engine of the library at `library` (a path)."""
    return CompiledDoStep(library)
