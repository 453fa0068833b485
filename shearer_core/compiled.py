"""The compiled C doStep (`_dostep.c`, generated): build it, load it with ctypes, call it.

    from shearer_core import compiled
    library = compiled.build(directory)            # cc -O2 -fPIC -shared ... _dostep.c -lm
    engine = compiled.load(library)                # a CompiledDoStep
    stepper = HeldInputStepper(params, x0, max_step, backend=engine)   # one C call per doStep

`build(directory, cc=None, name=None) -> Path` compiles the committed
`shearer_core/_dostep.c` (with `_dostep.h` beside it) into a shared library
in `directory` (`.so`; `.dll` for a mingw cross compiler; `.dylib` on macOS)
with CFLAGS: -O2, no -ffast-math, and -ffp-contract=off so that no compiler
fuses a*b + c into one rounding: the bits are Python's. cc: the compiler
(default `compiler()`: $CC, cc, gcc or clang); raises CompilerUnavailable
when there is none, RuntimeError with the compiler's output when it fails.

`load(path) -> CompiledDoStep` (OSError if the library cannot be loaded).
A CompiledDoStep has the doStep interface of the `shearer_core.backend`
engines, on ctypes buffers it makes itself:

- `do_step(x, H, n, inputs, p, external, outputs, work, where) -> int` and
  `outputs(x, inputs, p, external, out, work)`: `shearer_do_step` and
  `shearer_outputs` of `_dostep.h`, with the meaning of `shearer_core.dostep`
  (statuses dostep.OK, INPUT_NOT_FINITE, INPUT_TOO_LARGE, STATE_REFUSED).
  `outputs` takes `work` only for the engines' common signature (C needs none);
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
import subprocess
import sys
from pathlib import Path

from . import dostep

SOURCE = Path(__file__).with_name("_dostep.c")
HEADER = Path(__file__).with_name("_dostep.h")
CFLAGS = ("-O2", "-fPIC", "-shared", "-ffp-contract=off")


class CompilerUnavailable(RuntimeError):
    """No C compiler on this machine."""


def compiler() -> str | None:
    """The C compiler to use: $CC, else cc, gcc or clang on PATH; None if there is none."""
    for name in filter(None, (os.environ.get("CC"), "cc", "gcc", "clang")):
        path = shutil.which(name)
        if path:
            return path
    return None


def library_suffix(cc: str) -> str:
    if "mingw" in Path(cc).name:
        return ".dll"
    return ".dylib" if sys.platform == "darwin" else ".so"


def compile_shared(source: Path, library: Path, cc: str | None = None, include=()) -> Path:
    """cc CFLAGS -o library source -lm; returns library. Shared with the benchmark C build."""
    cc = cc or compiler()
    if cc is None:
        raise CompilerUnavailable("no C compiler found (set CC, or install cc/gcc/clang)")
    command = [cc, *CFLAGS, *(f"-I{path}" for path in include), "-o", str(library), str(source), "-lm"]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{done.stderr[-4000:]}")
    return library


def build(directory, cc: str | None = None, name: str = "shearer_dostep") -> Path:
    """Compile _dostep.c into directory/name + suffix; returns the library's path."""
    cc = cc or compiler()
    if cc is None:
        raise CompilerUnavailable("no C compiler found (set CC, or install cc/gcc/clang)")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    return compile_shared(SOURCE, directory / f"{name}{library_suffix(cc)}", cc, include=[SOURCE.parent])


class CompiledDoStep:
    """The doStep engine of a library made by `build` (see the module docstring)."""

    name = "c"

    def __init__(self, library):
        lib = ctypes.CDLL(str(library))
        double_p, long_p = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_long)
        self._do_step = lib.shearer_do_step
        self._do_step.argtypes = [double_p, ctypes.c_double, ctypes.c_long, double_p, double_p,
                                  ctypes.c_int, double_p, double_p, long_p]
        self._do_step.restype = ctypes.c_int
        self._outputs = lib.shearer_outputs
        self._outputs.argtypes = [double_p, double_p, double_p, ctypes.c_int, double_p]
        self._outputs.restype = None
        self._lib, self.path = lib, Path(library)

    def do_step(self, x, H, n, inputs, p, external, outputs, work, where) -> int:
        return self._do_step(x, H, n, inputs, p, 1 if external else 0, outputs, work, where)

    def outputs(self, x, inputs, p, external, out, work=None) -> None:
        self._outputs(x, inputs, p, 1 if external else 0, out)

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
