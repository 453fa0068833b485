"""The kernel and the one-call doStep as C, printed from the same cse (development only).

    python -m shearer_codegen.codegen          # also rewrites shearer_core/_dostep.c, _dostep.h
    python -m shearer_codegen.codegen_c OUT.c  # write the benchmark C source

`generate_dostep_c()` / `generate_dostep_h()` print the committed, generated
`shearer_core/_dostep.c` and `_dostep.h`: the kernel functions (static) and
shearer_core/integrator.py's and dostep.py's functions translated by
shearer_codegen.subset_c (DOSTEP_EXPORTS: those that are the API, `shearer_do_step`,
`shearer_outputs`, ...; the header's declarations are the translator's), API in
CONTRACT.md and the header. No C here restates a Python function. shearer_core.compiled
builds and loads them.

`generate_c()` prints the very assignments `codegen` writes into _kernel.py
(the same derivation, the same cse, the same LDL^T solve, the same printer),
as C: the expressions the Python printer makes from this model are valid C
(`*`, `/`, `+`, `-`, float literals, sqrt, and the kernel's own shearer_sin and
shearer_cos, which shearer_codegen.libm prints into both), and anything else,
a platform sin or cos included, is refused rather than mistranslated. The RK4 step and the
drivers (integrate_into, observe_into) are shearer_core.integrator's, translated by
shearer_codegen.subset_c, so results are the Python and numba backends' bits.

`build(directory)` compiles the benchmark C with shearer_core.compiled's
compiler and flags (-O2, no -ffast-math, -ffp-contract=off: IEEE arithmetic
as in Python) into a shared library and `CKernel` calls it with ctypes.
sympy is imported only when generating, so importing this module stays light.
"""
from __future__ import annotations

import ctypes
import hashlib
import sys
from pathlib import Path

import numpy as np

from shearer_core import compiled, dostep, integrator, model

from . import equations, libm
from .equations import c_function
from .subset_c import Export, Signature
from shearer_core.compiled import CompilerUnavailable, compiler  # noqa: F401 - this module's API

DOSTEP_C, DOSTEP_H = compiled.SOURCE, compiled.HEADER

N_STATES = 10
N_PORT = len(dostep.PORT)   # the kernel's port vector (_kernel.PORT): the hydraulic port, the arm torques
CFLAGS = compiled.CFLAGS

# The kernel's C functions: their array parameters, the last one written (out), the others read.
_KERNEL_ARRAYS = {"accelerations_into": ("x", "f", "port", "p", "out"),
                  "port_strokes_into": ("x", "p", "out"),
                  "port_forces_into": ("x", "port", "p", "out"),
                  "observables_into": ("x", "p", "out"),
                  "state_lengths_into": ("x", "p", "out")}
KERNEL_SIGNATURES = {name: Signature("void", (True,) * (len(arrays) - 1) + (False,))
                      for name, arrays in _KERNEL_ARRAYS.items()}
RK4_FUNCTIONS = ("derivative_into", "rk4_step")                     # the benchmark's
BENCH_FUNCTIONS = (*RK4_FUNCTIONS, "integrate_into", "observe_into")   # with the drivers, exported:
BENCH_EXPORTS = {"integrate_into": Export("integrate_into", scalars={"n_steps": "long", "every": "long"}),
                 "observe_into": Export("observe_into", scalars={"n": "long"})}
DOSTEP_RK4_FUNCTIONS = (*RK4_FUNCTIONS, "held_rows", "advance_held")  # the doStep's


DOSTEP_FUNCTIONS = None   # dostep.py's: all of them, translated

# dostep.py's functions that are _dostep.h's API: C name, C types of the int return and scalars.
_STATUS = dict(returns="int", scalars={"external": "int", "n": "long"})
DOSTEP_EXPORTS = {
    "_input_code": Export("shearer_input_code", returns="int"),
    "do_step": Export("shearer_do_step", **_STATUS),
    "do_step_sourced": Export("shearer_do_step_sourced", **_STATUS),
    "check_state": Export("shearer_check_state", **_STATUS),
    "time_matches": Export("shearer_time_matches", returns="int"),
    "substep_count": Export("shearer_substep_count", returns="long"),
    "port_strokes": Export("shearer_port_strokes"),
    "refer_port": Export("shearer_refer_port"),
    "next_reference": Export("shearer_next_reference"),
    "outputs": Export("shearer_outputs", scalars={"external": "int"}),
}
# do_step_sourced's source: _dostep.h's shearer_stage_source(env, tau, stage, where) -> status
DOSTEP_CALLBACKS = {"stage_source": ("shearer_stage_source", Signature("int", (None, False, False)))}


def translated_c(rk4_functions, dostep_functions=(), printed=None, prototypes=None, known=None) -> str:
    """integrator.py's and dostep.py's functions, translated (shearer_codegen.subset_c; dostep's
    constants from its namespace, each printed once), on work rows of WORK_COLS doubles (COLS).
    dostep_functions: names, None for all, () for none. printed: see subset_c.translate (filled);
    prototypes: filled with the C declaration of each dostep function; known: filled with the
    C functions defined (name -> subset_c.Signature)."""
    lines = ["", f"#define COLS {dostep.WORK_COLS}", ""]
    known = {} if known is None else known
    known.update(KERNEL_SIGNATURES)
    printed = {} if printed is None else printed
    lines += libm.module_c_lines(integrator.__file__, externals=known, functions=rk4_functions, row_width="COLS",
                                 values=vars(integrator), printed=printed, exports=BENCH_EXPORTS)
    if dostep_functions != ():
        lines += libm.module_c_lines(dostep.__file__, externals=known, functions=dostep_functions, row_width="COLS",
                                     values=vars(dostep), printed=printed, exports=DOSTEP_EXPORTS,
                                     callbacks=DOSTEP_CALLBACKS, prototypes=prototypes)
    return "\n".join(lines)


def dostep_scope() -> tuple:
    """(functions, printed) of _dostep.c, for a unit that includes it (_jacobian.c): the C
    functions it defines (name -> subset_c.Signature) and the constants it printed."""
    known, printed = {}, {}
    translated_c(DOSTEP_RK4_FUNCTIONS, DOSTEP_FUNCTIONS, printed=printed, known=known)
    return known, printed


def dostep_prototypes() -> dict:
    """dostep.py's function name -> its C declaration in _dostep.c (no sympy needed)."""
    prototypes = {}
    translated_c(DOSTEP_RK4_FUNCTIONS, DOSTEP_FUNCTIONS, prototypes=prototypes)
    return prototypes


def _kernel_functions(d, storage=""):
    """The kernel's functions as C lines (storage: "" or "static ")."""
    printer = equations.c_printer()
    pairs, names = equations.accelerations_equations(d)
    bodies = {"accelerations_into": (equations.unpack_lines(d, with_loads=True)
                                     + equations.emit_assignments(printer, pairs) + equations.solve_lines(names)),
              "port_strokes_into": equations.port_strokes_lines(d, printer),
              "port_forces_into": equations.port_forces_lines(d, printer),
              "observables_into": equations.observables_lines(d, printer),
              "state_lengths_into": equations.state_lengths_lines(d, printer)}
    body = []
    for name, arrays in _KERNEL_ARRAYS.items():
        params = ", ".join(f"{'' if array == 'out' else 'const '}double *{array}" for array in arrays)
        body += c_function(f"{storage}void {name}({params})", bodies[name])
    return body


def generate_c() -> str:
    """Benchmark C source: the kernel functions, integrator.py's integrate_into and observe_into."""
    import sympy as sp

    from . import derivation

    d = derivation.derive()
    header = [
        "/* GENERATED by shearer_codegen.codegen_c from shearer_codegen/derivation.py: do not edit.",
        f"   source-hash: {dostep_source_hash()}  sympy-version: {sp.__version__}",
        "   The equations of shearer_core/_kernel.py, printed as C, and the RK4 of integrator.py. */",
        "#include <math.h>",
        "",
    ]
    rest = "\n".join(_kernel_functions(d)) + translated_c(BENCH_FUNCTIONS)
    return "\n".join(header + libm.c_lines(libm.called(rest))) + "\n" + rest


# What shapes the generated doStep C besides the derivation: the translated Python and its constants.
_DOSTEP_SOURCES = ("shearer_codegen/derivation.py", "shearer_codegen/equations.py", "shearer_codegen/codegen_c.py",
                   "shearer_codegen/libm.py", "shearer_codegen/libm_source.py", "shearer_codegen/subset_c.py",
                   "shearer_core/dostep.py", "shearer_core/integrator.py")


def dostep_source_hash() -> str:
    """Hash of what _dostep.c/.h are made from: the derivation and printers, the Python they
    translate, the parameter, input and output order and the state bounds."""
    root = Path(__file__).resolve().parent.parent
    digest = hashlib.sha256()
    for name in _DOSTEP_SOURCES:
        digest.update((root / name).read_bytes())
    from shearer_core.params import field_names
    from shearer_core.stepper import OUTPUT_NAMES
    digest.update(repr((field_names(), dostep.INPUTS, OUTPUT_NAMES, model.THETA_LIMIT, model.ROCKER_LIMIT,
                        model.WALKING_RANGE, model.CYLINDER_MIN, model.RATE_LIMITS)).encode())
    return digest.hexdigest()[:16]


def _generated_banner(what):
    import sympy as sp
    return [f"/* GENERATED by shearer_codegen.codegen_c from shearer_codegen/derivation.py and {what}: do not edit.",
            "   Regenerate with:  python -m shearer_codegen.codegen",
            f"   source-hash: {dostep_source_hash()}  sympy-version: {sp.__version__} */"]


def wrapped(prototype, width=110):
    """A C declaration broken after commas into lines of at most width, continued under its "("."""
    indent = " " * (prototype.index("(") + 1)
    lines, line = [], ""
    for part in prototype.split(", "):
        candidate = f"{line}, {part}" if line else part
        if line and len(candidate) > width:
            lines.append(line + ",")
            line = indent + part
        else:
            line = candidate
    return "\n".join(lines + [line])


def _c_strings(names):
    return "{" + ", ".join(f'"{name}"' for name in names) + "}"


def generate_dostep_h() -> str:
    """The header of the doStep library (the API of CONTRACT.md, plus name tables for messages)."""
    from shearer_core.params import field_names
    from shearer_core.stepper import OUTPUT_NAMES
    # _dostep.c's own declarations of dostep.py's exported functions (the library's three with
    # SHEARER_DOSTEP_API)
    api = {name: wrapped(("SHEARER_DOSTEP_API " if DOSTEP_EXPORTS[name].name in compiled.API else "") + prototype)
           for name, prototype in dostep_prototypes().items() if name in DOSTEP_EXPORTS}
    lines = _generated_banner("shearer_core/dostep.py") + [
        "/* The shearer's doStep in one call (shearer_core/dostep.py, translated: the same bits). */",
        "#ifndef SHEARER_DOSTEP_H",
        "#define SHEARER_DOSTEP_H",
        "",
        f"#define SHEARER_N_STATES {dostep.N_STATES}",
        f"#define SHEARER_N_PARAMS {dostep.N_PARAMS}        /* ShearerParams fields, field order */",
        f"#define SHEARER_N_INPUTS {dostep.N_INPUTS}        /* {', '.join(dostep.INPUTS)} */",
        f"#define SHEARER_N_OUTPUTS {dostep.N_OUTPUTS}       /* stepper.OUTPUT_NAMES: q, qd, OBSERVABLES */",
        f"#define SHEARER_WORK_SIZE {dostep.WORK_SIZE}      /* doubles of scratch the caller provides */",
        f"#define SHEARER_MAX_INPUT {dostep.MAX_INPUT:g}",
        f"#define SHEARER_N_DERIVATIVE_ORDERS {dostep.N_DERIVATIVE_ORDERS}   /* input derivatives: orders 1..this */",
        f"#define SHEARER_N_DERIVATIVES {dostep.N_DERIVATIVES}         /* SHEARER_N_DERIVATIVE_ORDERS rows of "
        "SHEARER_N_INPUTS */",
        f"#define SHEARER_N_RATED {len(dostep.RATED)}                /* {', '.join(dostep.RATED)}: "
        "the inputs whose derivatives a step uses */",
        f"#define SHEARER_ARM_INPUT {dostep.ARM}              /* tau_arm1, tau_arm2 from here on: always in use, "
        "held */",
        f"#define SHEARER_MAX_INPUT_DERIVATIVE {{{', '.join(f'{v:g}' for v in dostep.MAX_INPUT_DERIVATIVE)}}}"
        "   /* |u'|, |u''| */",
        f"/* after SHEARER_STATE_REFUSED the refused state is work[SHEARER_TRIAL_OFFSET .. + 10] */",
        f"#define SHEARER_TRIAL_OFFSET {dostep.ROW_TRIAL * dostep.WORK_COLS}",
        "",
        "/* status codes */",
        f"#define SHEARER_OK {dostep.OK}",
        f"#define SHEARER_INPUT_NOT_FINITE {dostep.INPUT_NOT_FINITE}  /* *where = input index */",
        f"#define SHEARER_INPUT_TOO_LARGE  {dostep.INPUT_TOO_LARGE}  /* *where = input index */",
        f"#define SHEARER_STATE_REFUSED    {dostep.STATE_REFUSED}  /* *where = index in SHEARER_STATE_CHECKS */",
        f"#define SHEARER_DERIVATIVE_NOT_FINITE {dostep.DERIVATIVE_NOT_FINITE}  /* *where = index in the derivatives */",
        f"#define SHEARER_DERIVATIVE_TOO_LARGE  {dostep.DERIVATIVE_TOO_LARGE}  /* *where = index in the derivatives */",
        f"#define SHEARER_SOURCE_ENDED {dostep.SOURCE_ENDED}  /* shearer_do_step_sourced: the source ended the step */",
        "",
        "/* Names for messages, in index order. */",
        f"#define SHEARER_INPUT_NAMES {_c_strings(dostep.INPUTS)}",
        f"#define SHEARER_INPUT_UNITS {_c_strings(dostep.INPUT_UNITS)}",
        f"#define SHEARER_DERIVATIVE_NAMES {_c_strings(dostep.DERIVATIVE_NAMES)}",
        f"#define SHEARER_DERIVATIVE_UNITS {_c_strings(dostep.DERIVATIVE_UNITS)}",
        f"#define SHEARER_OUTPUT_NAMES {_c_strings(OUTPUT_NAMES)}",
        f"#define SHEARER_PARAM_NAMES {_c_strings(field_names())}",
        f"#define SHEARER_STATE_CHECKS {_c_strings(dostep.STATE_CHECKS)}",
        "",
        "/* SHEARER_DOSTEP_EXPORT: built as a library of its own (the pythonfmu FMU's resources/dostep/,",
        "   compiled with hidden visibility): shearer_do_step, shearer_do_step_sourced and shearer_outputs are its",
        "   API, the rest",
        "   stays hidden (Windows: the linker's .def list decides). */",
        "#if defined(SHEARER_DOSTEP_EXPORT) && !defined(_WIN32)",
        "#define SHEARER_DOSTEP_API __attribute__((visibility(\"default\")))",
        "#else",
        "#define SHEARER_DOSTEP_API",
        "#endif",
        "",
        "/* n RK4 substeps of H/n with the inputs held, or extrapolated from their time derivatives.",
        "   derivatives: NULL (held), or SHEARER_N_DERIVATIVES values, one row of SHEARER_N_INPUTS per",
        "   order (1, 2), the inputs' derivatives at the step's start: a stage at tau into the step sees",
        "   u + tau (u' + 0.5 tau u'') for the SHEARER_N_RATED inputs in use (those of K_cyl, C_cyl, tau_arm",
        "   are not read: held); all zero is the held step, bit for bit. p: parameter vector as given (the function itself",
        "   zeroes k3, k4, c3, c4 when external, and ignores inputs 4..9 when not).",
        "   On SHEARER_OK, x (10) and outputs are updated; otherwise neither is touched. */",
        api["do_step"],
        "/* The inputs at t_k + tau inside a step (FMI 3.0's intermediate update): write the",
        "   SHEARER_N_RATED inputs' values in use (f1..f4, then F_cyl1, F_cyl2 with external hydraulics) into",
        "   stage and return SHEARER_OK, or a status that ends the step (*where: the source's). */",
        "typedef int (*shearer_stage_source)(void *env, double tau, double *stage, long *where);",
        "/* shearer_do_step with the inputs inside the step from source(source_env, tau, ...)",
        "   (dostep.do_step_sourced): the step starts from inputs; at tau = (j + 1/2) h and (j + 1) h of each",
        "   substep j, in time order, source gives the rated inputs there, each checked as an input",
        "   (*where: its index). */",
        api["do_step_sourced"],
        "/* outputs of state x into out (initialization, state restore); F_hyd1/2 = -applied cylinder force",
        "   when external (for a step starting at x: -F_cyl); work: SHEARER_WORK_SIZE doubles. */",
        api["outputs"],
        "/* SHEARER_OK if state x passes the doStep's state checks (dostep.check_state), else",
        "   SHEARER_STATE_REFUSED with *where as after a step; work: SHEARER_WORK_SIZE doubles. */",
        api["check_state"],
        f"/* dostep.substep_count: ceil(H / max_step) robust to round-off, >= 1; 0 if more than "
        f"{dostep.MAX_SUBSTEPS} */",
        api["substep_count"],
        "/* dostep._input_code: SHEARER_OK, or why an input value cannot drive a step (not finite, beyond",
        "   SHEARER_MAX_INPUT): the check of every input the doStep uses */",
        api["_input_code"],
        "/* dostep.time_matches: whether a doStep at t starts at model_time */",
        api["time_matches"],
        f"#define SHEARER_MAX_SUBSTEPS {dostep.MAX_SUBSTEPS}L",
        "/* the hydraulic port (hydraulics.PortReference): strokes = s3, s3_dot, s4, s4_dot of an output",
        "   vector; F_cyl in inputs moved from reference (s_ref1, s_dot_ref1, s_ref2, s_dot_ref2) to strokes",
        "   (unchanged if any F, K, C is unusable); the reference after a step of H from strokes. */",
        api["port_strokes"],
        api["refer_port"],
        api["next_reference"],
        "",
        "#endif",
    ]
    return "\n".join(lines) + "\n"


def generate_dostep_c() -> str:
    """The doStep library: the kernel (static), integrator's RK4 and dostep.py, as C."""
    from . import derivation

    d = derivation.derive()
    header = _generated_banner("shearer_core/dostep.py") + [
        "/* The shearer's doStep in one call: shearer_core/_kernel.py's equations printed as C from the",
        "   same cse, integrator.py's RK4 and dostep.py, operation for operation. API: _dostep.h. */",
        "#include <math.h>",
        '#include "_dostep.h"',
        "",
    ]
    rest = ("\n".join(_kernel_functions(d, storage="static "))
            + translated_c(DOSTEP_RK4_FUNCTIONS, DOSTEP_FUNCTIONS))
    return "\n".join(header + libm.c_lines(libm.called(rest))) + "\n" + rest


def write_dostep() -> list:
    """Write shearer_core/_dostep.c and _dostep.h; returns their paths."""
    DOSTEP_H.write_text(generate_dostep_h())
    DOSTEP_C.write_text(generate_dostep_c())
    return [DOSTEP_C, DOSTEP_H]


def committed_dostep_hash(path: Path = DOSTEP_C) -> str | None:
    for line in path.read_text().splitlines()[:4]:
        if "source-hash: " in line:
            return line.split("source-hash: ", 1)[1].split()[0]
    return None


def dostep_is_fresh() -> bool:
    return (committed_dostep_hash(DOSTEP_C) == committed_dostep_hash(DOSTEP_H) == dostep_source_hash()
            and DOSTEP_C.read_text() == generate_dostep_c() and DOSTEP_H.read_text() == generate_dostep_h())


def build(directory, source: str | None = None) -> Path:
    """Write the benchmark C source into directory and compile it; returns the shared library's path."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    c_file, library = directory / "shearer_kernel.c", directory / "shearer_kernel.so"
    c_file.write_text(generate_c() if source is None else source)
    return compiled.compile_shared(c_file, library)


def _doubles(array, shape):
    """array as a C-contiguous float64 array of `shape` (raises on a size mismatch)."""
    return np.ascontiguousarray(array, dtype=float).reshape(shape)


class CKernel:
    """ctypes access to a library made by `build`, on numpy arrays."""

    def __init__(self, library):
        lib = ctypes.CDLL(str(library))
        ptr, long_, double = ctypes.POINTER(ctypes.c_double), ctypes.c_long, ctypes.c_double
        lib.accelerations_into.argtypes = [ptr] * 5
        lib.observables_into.argtypes = [ptr] * 3
        lib.integrate_into.argtypes = [ptr, double, long_, ptr, ptr, ptr, long_, ptr, ptr, ptr]
        lib.observe_into.argtypes = [ptr, long_, ptr, ptr]
        for function in (lib.accelerations_into, lib.observables_into, lib.integrate_into, lib.observe_into):
            function.restype = None
        self._lib, self._ptr = lib, ptr
        self.path = Path(library)

    def _p(self, array):
        return array.ctypes.data_as(self._ptr)

    def accelerations(self, q, qd, f, port, p) -> np.ndarray:
        args = [np.concatenate([_doubles(q, 5), _doubles(qd, 5)]), _doubles(f, 4), _doubles(port, N_PORT), _doubles(p, -1)]
        out = np.zeros(5)
        self._lib.accelerations_into(*map(self._p, args), self._p(out))
        return out

    def integrate(self, x0, dt, n_steps, stage_loads, port, p, every=1):
        """(final state, states: n_steps // every + 1 rows of 10), as integrate_into."""
        x = _doubles(x0, N_STATES).copy()
        loads = _doubles(stage_loads, (2 * n_steps + 1, 4))
        out = np.zeros((n_steps // every + 1, N_STATES))
        x_new, work = np.zeros(N_STATES), np.zeros(6 * dostep.WORK_COLS)   # rk4_step's rows
        self._lib.integrate_into(self._p(x), float(dt), int(n_steps), self._p(loads),
                                 self._p(_doubles(port, N_PORT)), self._p(_doubles(p, -1)), int(every), self._p(out),
                                 self._p(x_new), self._p(work))
        return x, out

    def observe(self, states, p, n_observables=integrator.N_OBSERVABLES) -> np.ndarray:
        """The first n_observables OBSERVABLES of each state (rows of 10), as observe_into."""
        states = _doubles(states, (-1, N_STATES))
        out = np.zeros((states.shape[0], integrator.N_OBSERVABLES))
        self._lib.observe_into(self._p(states), states.shape[0], self._p(_doubles(p, -1)), self._p(out))
        return out[:, :n_observables]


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
