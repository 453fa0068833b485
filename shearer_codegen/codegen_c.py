"""A C build of the generated kernel and the RK4 driver, for benchmarks (development only).

    python -m shearer_codegen.codegen_c OUT.c    # write the C source

`generate_c()` prints the very assignments `codegen` writes into _kernel.py
(the same derivation, the same cse, the same LDL^T solve, the same printer),
as C: the expressions the Python printer makes from this model are valid C
(`*`, `/`, `+`, `-`, float literals, sin, cos, sqrt), and anything else is
refused rather than mistranslated. The RK4 step and drivers mirror
shearer_core.integrator operation for operation, so results agree with the
Python and numba backends to round-off.

`build(directory)` compiles it with the system's C compiler (-O2, no
-ffast-math, so IEEE arithmetic as in Python) into a shared library and
`CKernel` calls it with ctypes. sympy is imported only when generating, so
importing this module stays light.
"""
from __future__ import annotations

import ctypes
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

N_STATES = 10
N_PORT = 10     # the kernel's hydraulic port vector (_kernel.PORT)
CFLAGS = ("-O2", "-shared", "-fPIC")
_C_FUNCTIONS = {"sin", "cos", "sqrt", "pow"}
_STATEMENT = re.compile(r"^    (\w+(?:\[\d+\])?) = (.+)$")

_DRIVERS = """
static void derivative(const double *x, const double *f, const double *port, const double *p,
                       double *dx, double *acc)
{
    accelerations_into(x, x + 5, f, port, p, acc);
    for (int i = 0; i < 5; i++) {
        dx[i] = x[5 + i];
        dx[5 + i] = acc[i];
    }
}

/* One RK4 step from x into x_new, as shearer_core.integrator.rk4_step. */
static void rk4_step(const double *x, double dt, const double *f_start, const double *f_mid,
                     const double *f_end, const double *port, const double *p, double *x_new)
{
    double k1[10], k2[10], k3[10], k4[10], stage[10], acc[5];
    derivative(x, f_start, port, p, k1, acc);
    for (int i = 0; i < 10; i++) stage[i] = x[i] + 0.5 * dt * k1[i];
    derivative(stage, f_mid, port, p, k2, acc);
    for (int i = 0; i < 10; i++) stage[i] = x[i] + 0.5 * dt * k2[i];
    derivative(stage, f_mid, port, p, k3, acc);
    for (int i = 0; i < 10; i++) stage[i] = x[i] + dt * k3[i];
    derivative(stage, f_end, port, p, k4, acc);
    for (int i = 0; i < 10; i++)
        x_new[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

/* As shearer_core.integrator.integrate_into: n_steps RK4 steps from x (updated
   in place), x0 and every `every`-th state into out (rows of 10); stage_loads
   has 2 n_steps + 1 rows of 4 (t_0, t_0 + dt/2, t_1, ...). */
void integrate(double *x, double dt, long n_steps, const double *stage_loads, const double *port,
               const double *p, long every, double *out)
{
    double x_new[10];
    long row = 1;
    for (int i = 0; i < 10; i++) out[i] = x[i];
    for (long n = 0; n < n_steps; n++) {
        rk4_step(x, dt, stage_loads + 8 * n, stage_loads + 8 * n + 4, stage_loads + 8 * n + 8,
                 port, p, x_new);
        for (int i = 0; i < 10; i++) x[i] = x_new[i];
        if ((n + 1) % every == 0) {
            for (int i = 0; i < 10; i++) out[10 * row + i] = x[i];
            row++;
        }
    }
}

/* observables_into for each of n states (rows of 10) into rows of n_observables. */
void observe(const double *states, long n, const double *p, long n_observables, double *out)
{
    for (long k = 0; k < n; k++)
        observables_into(states + 10 * k, states + 10 * k + 5, p, out + n_observables * k);
}
"""


def _c_printer():
    from .codegen import _KernelPrinter

    class CPrinter(_KernelPrinter):
        """The kernel's printer; a power it would print as ** becomes pow()."""

        def _print_Pow(self, expr, rational=False):
            text = super()._print_Pow(expr, rational)
            if "**" in text:
                return f"pow({self._print(expr.base)}, {self._print(expr.exp)})"
            return text

    return CPrinter()


def _c_statement(line: str) -> str:
    """One `    name = expr` line of the Python kernel as a C statement."""
    match = _STATEMENT.match(line)
    if not match:
        raise ValueError(f"not a kernel assignment: {line!r}")
    target, expr = match.groups()
    called = set(re.findall(r"([A-Za-z_]\w*)\s*\(", expr))
    if called - _C_FUNCTIONS or "**" in expr or " if " in expr or "%" in expr:
        raise ValueError(f"no faithful C for {expr!r}")
    return f"    {target} = {expr};" if "[" in target else f"    const double {target} = {expr};"


def _function(signature, python_lines):
    return [signature, "{"] + [_c_statement(line) for line in python_lines] + ["}", ""]


def generate_c() -> str:
    """C source of accelerations_into, observables_into, integrate and observe."""
    import sympy as sp

    from . import codegen, derivation

    d = derivation.derive()
    printer = _c_printer()
    pairs, names = codegen._accelerations_equations(d)
    accelerations = (codegen._unpack_lines(d, with_loads=True)
                     + codegen._emit_assignments(printer, pairs) + codegen._solve_lines(names))
    observables = codegen._observables_lines(d, printer)
    header = [
        "/* GENERATED by shearer_codegen.codegen_c from shearer_codegen/derivation.py: do not edit.",
        f"   source-hash: {codegen.source_hash()}  sympy-version: {sp.__version__}",
        "   The equations of shearer_core/_kernel.py, printed as C, and the RK4 of integrator.py. */",
        "#include <math.h>",
        "",
    ]
    body = _function("void accelerations_into(const double *q, const double *qd, const double *f, "
                     "const double *port, const double *p, double *out)", accelerations)
    body += _function("void observables_into(const double *q, const double *qd, const double *p, "
                      "double *out)", observables)
    return "\n".join(header + body) + _DRIVERS


def compiler() -> str | None:
    """The C compiler to use: $CC, else cc, gcc or clang on PATH; None if there is none."""
    for name in filter(None, (os.environ.get("CC"), "cc", "gcc", "clang")):
        path = shutil.which(name)
        if path:
            return path
    return None


class CompilerUnavailable(RuntimeError):
    """No C compiler on this machine."""


def build(directory, source: str | None = None) -> Path:
    """Write the C source into directory and compile it; returns the shared library's path."""
    cc = compiler()
    if cc is None:
        raise CompilerUnavailable("no C compiler found (set CC, or install cc/gcc/clang)")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    c_file, library = directory / "shearer_kernel.c", directory / "shearer_kernel.so"
    c_file.write_text(generate_c() if source is None else source)
    done = subprocess.run([cc, *CFLAGS, "-o", str(library), str(c_file), "-lm"],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{cc} failed:\n{done.stderr[-4000:]}")
    return library


def _doubles(array, shape):
    """array as a C-contiguous float64 array of `shape` (raises on a size mismatch)."""
    return np.ascontiguousarray(array, dtype=float).reshape(shape)


class CKernel:
    """ctypes access to a library made by `build`, on numpy arrays."""

    def __init__(self, library):
        lib = ctypes.CDLL(str(library))
        ptr, long_, double = ctypes.POINTER(ctypes.c_double), ctypes.c_long, ctypes.c_double
        lib.accelerations_into.argtypes = [ptr] * 6
        lib.observables_into.argtypes = [ptr] * 4
        lib.integrate.argtypes = [ptr, double, long_, ptr, ptr, ptr, long_, ptr]
        lib.observe.argtypes = [ptr, long_, ptr, long_, ptr]
        for function in (lib.accelerations_into, lib.observables_into, lib.integrate, lib.observe):
            function.restype = None
        self._lib, self._ptr = lib, ptr
        self.path = Path(library)

    def _p(self, array):
        return array.ctypes.data_as(self._ptr)

    def accelerations(self, q, qd, f, port, p) -> np.ndarray:
        args = [_doubles(q, 5), _doubles(qd, 5), _doubles(f, 4), _doubles(port, N_PORT), _doubles(p, -1)]
        out = np.zeros(5)
        self._lib.accelerations_into(*map(self._p, args), self._p(out))
        return out

    def integrate(self, x0, dt, n_steps, stage_loads, port, p, every=1):
        """(final state, states: n_steps // every + 1 rows of 10), as integrate_into."""
        x = _doubles(x0, N_STATES).copy()
        loads = _doubles(stage_loads, (2 * n_steps + 1, 4))
        out = np.zeros((n_steps // every + 1, N_STATES))
        self._lib.integrate(self._p(x), float(dt), int(n_steps), self._p(loads),
                            self._p(_doubles(port, N_PORT)), self._p(_doubles(p, -1)), int(every), self._p(out))
        return x, out

    def observe(self, states, p, n_observables) -> np.ndarray:
        states = _doubles(states, (-1, N_STATES))
        out = np.zeros((states.shape[0], n_observables))
        self._lib.observe(self._p(states), states.shape[0], self._p(_doubles(p, -1)),
                          int(n_observables), self._p(out))
        return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m shearer_codegen.codegen_c OUT.c", file=sys.stderr)
        return 2
    Path(argv[0]).write_text(generate_c())
    print(f"wrote {argv[0]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
