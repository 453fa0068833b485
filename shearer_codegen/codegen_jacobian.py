"""Exact partial derivatives of the state derivatives and the outputs, generated (development only).

    python -m shearer_codegen.codegen   # also rewrites shearer_core/_jacobian.py, _jacobian.c, _jacobian.h

From the derivation's M(q) qdd = rhs(q, qd, f, F_port), differentiating both sides:

    d(qdd)/dz = M^-1 (drhs/dz - (dM/dz) qdd),   drhs/dz = drhs/dz|F_port + drhs/dF_port dF_port/dz

for z = the coordinates, the rates, the loads and the 12 port values (forces, impedances, the
reference strokes, the arm torques). The partial derivatives of M (of q only) and of rhs and the port law are
sympy derivatives of the derivation's expressions, minus dM/dz qdd, in one cse group; qdd itself
comes from the kernel's own assignments (the same cse, the same LDL^T factorization: the same bits
as accelerations_into), and the 24 right-hand sides are solved with those very factors. The
observables' and the port forces' derivatives are plain sympy derivatives, cse'd. No finite
differences anywhere.

Printed twice from the same assignments, through the kernel's printers (so whatever
name mapping those printers apply, sin/cos included, applies here):
- shearer_core/_jacobian.py: plain Python on scalars, numba-compilable like the kernel;
- shearer_core/_jacobian.c/.h: the same functions (static) and shearer_core/jacobian.py's
  derivatives, state_jacobian, output_jacobian translated by shearer_codegen.subset_c
  (JACOBIAN_EXPORTS: shearer_derivatives, ...; the header's declarations are the translator's);
  _jacobian.c includes _dostep.c, so the native FMU compiles one generated translation unit
  (the printed libm and the kernel once).
"""
from __future__ import annotations

import hashlib
import re
from pathlib import Path

import sympy as sp

from shearer_core._kernel import PORT
from shearer_core.model import COORDINATES, LOADS, RATES

from . import codegen_c, derivation, equations, libm
from .subset_c import Export, Signature

ROOT = Path(__file__).resolve().parent.parent
JACOBIAN_PY = ROOT / "shearer_core" / "_jacobian.py"
JACOBIAN_C = ROOT / "shearer_core" / "_jacobian.c"
JACOBIAN_H = ROOT / "shearer_core" / "_jacobian.h"
# What shapes the generated files: the derivation, the kernel's equations and printers, this
# generator, the translator and the Python it translates.
_SOURCES = ("shearer_codegen/derivation.py", "shearer_codegen/equations.py",
            "shearer_codegen/codegen_jacobian.py", "shearer_codegen/libm.py", "shearer_codegen/libm_source.py",
            "shearer_codegen/subset_c.py", "shearer_codegen/codegen_c.py",
            "shearer_core/jacobian.py", "shearer_core/dostep.py", "shearer_core/integrator.py")


COLUMNS = COORDINATES + RATES + LOADS + PORT   # the z of accelerations_jacobian_into, in order


def source_hash() -> str:
    digest = hashlib.sha256()
    for name in _SOURCES:
        digest.update((ROOT / name).read_bytes())
    from shearer_core.params import field_names
    digest.update(repr(field_names()).encode())
    return digest.hexdigest()[:16]


def columns(d) -> list:
    """The z of d(qdd)/dz: coordinates, rates, loads, the 12 port values (kernel order)."""
    z = list(d.q) + list(d.qd) + list(d.f) + list(d.port)
    assert tuple(str(v) for v in z) == COLUMNS
    return z


def _port_force_exprs(d):
    """F_port in q, qd and the port (the strokes substituted)."""
    strokes = dict(zip(d.stroke_symbols, d.strokes))
    return [F.subs(strokes) for F in d.port_forces]


# -- d(qdd)/dz -------------------------------------------------------------------------------------

def _solve_structure(solve_lines):
    """The kernel solve's factor names present (l{i}{j}: the others are structurally zero)."""
    return {tuple(int(c) for c in m.group(1)) for line in solve_lines
            for m in [re.match(r"\s*l(\d\d) = ", line)] if m}


def _column_solve_lines(n, present, b, c, indent="    "):
    """Forward and back substitution of L D L^T x = b (b[i]: names) with the kernel's factors,
    in the kernel solve's own form; returns (lines, names of x)."""
    y = [f"jy{i}_{c}" for i in range(n)]
    x = [f"jx{i}_{c}" for i in range(n)]
    lines = []
    for i in range(n):
        terms = [f"l{i}{k}*{y[k]}" for k in range(i) if (i, k) in present]
        lines.append(f"{indent}{y[i]} = {b[i]}" + "".join(f" - {t}" for t in terms))
    for i in reversed(range(n)):
        terms = [f"l{k}{i}*{x[k]}" for k in range(i + 1, n) if (k, i) in present]
        lines.append(f"{indent}{x[i]} = {y[i]}/d{i}" + "".join(f" - {t}" for t in terms))
    return lines, x


def _accelerations_jacobian_items(d):
    """Body of accelerations_jacobian_into: the kernel's assignments and solve (qdd into acc), then
    the derivative group and its 24 solves (d(qdd_a)/dz_c into out[24 a + c])."""
    n = 5
    pairs, names = equations.accelerations_equations(d)
    solve = equations.ldlt_solve_lines(
        n, entry=lambda i, j: names[(min(i, j), max(i, j))],
        zero=lambda i, j: (min(i, j), max(i, j)) not in names,
        rhs_names=[f"r{i}" for i in range(n)], out="acc")
    present = _solve_structure(solve)
    qdd = sp.symbols(f"x0:{n}")   # the solve's names for qdd
    z = columns(d)
    F = _port_force_exprs(d)
    M = d.mass_matrix
    exprs = []
    for a in range(n):
        dr_dF = [sp.diff(d.rhs[a], Fi) for Fi in d.F_port]
        for v in z:
            e = sp.diff(d.rhs[a], v) + sum(dr_dF[i] * sp.diff(F[i], v) for i in range(2))
            if v in d.q:
                e -= sum(sp.diff(M[a, b], v) * qdd[b] for b in range(n))
            exprs.append(e)
    replacements, reduced = equations.cse(exprs, "j")
    items = equations.unpack_lines(d, with_loads=True) + list(pairs) + solve + list(replacements)
    width = len(z)
    for c in range(width):
        column = reduced[c::width]
        if all(e == 0 for e in column):
            items += [f"    out[{width * a + c}] = 0.0" for a in range(n)]
            continue
        b = [f"jb{a}_{c}" for a in range(n)]
        items += list(zip(b, column))
        solve_lines, x = _column_solve_lines(n, present, b, c)
        items += solve_lines
        items += [f"    out[{width * a + c}] = {x[a]}" for a in range(n)]
    return items


# -- d(observables)/dx and d(F_port)/d(x, port) ----------------------------------------------------

def _observables_total(d):
    """The observables as observables_into sums them: E_pot with the traction springs' share."""
    paper, traction = equations.observables_exprs(d)
    total = list(paper)
    total[equations.E_POT] = total[equations.E_POT] + traction[0]
    return total + list(traction[1:])


def _matrix_items(exprs):
    replacements, reduced = equations.cse(exprs, "j")
    return list(replacements) + [(f"out[{k}]", e) for k, e in enumerate(reduced)]


def _observables_jacobian_items(d):
    x = list(d.q) + list(d.qd)
    exprs = [sp.diff(o, v) for o in _observables_total(d) for v in x]
    return equations.unpack_lines(d, with_loads=False) + _matrix_items(exprs)


def _port_forces_jacobian_items(d):
    z = list(d.q) + list(d.qd) + list(d.port)
    exprs = [sp.diff(F, v) for F in _port_force_exprs(d) for v in z]
    return equations.unpack_lines(d, with_loads=False, with_port=True) + _matrix_items(exprs)


# -- the three functions, as Python and as C -------------------------------------------------------

_DOCS = {
    "accelerations_jacobian_into": (
        "(x, f, port, p, acc, out)",
        [f"Write qdd into acc[0:5] (accelerations_into's bits) and d(qdd_a)/dz_c into out[{len(COLUMNS)} a + c],",
         "z = COLUMNS: u..phi2, their rates, f1..f4, the 12 port values (_kernel.PORT, s_k held)."]),
    "observables_jacobian_into": (
        "(x, p, out)",
        ["Write d(OBSERVABLES[i])/dx_k into out[10 i + k], x = (q, qd), as observables_into sums them."]),
    "port_forces_jacobian_into": (
        "(x, port, p, out)",
        ["Write d(F_port_i)/dz_k into out[22 i + k], z = (q, qd, the 12 port values): the derivatives",
         "of port_forces_into (s_k, s_dot_k held)."]),
}
_C_SIGNATURES = {
    "accelerations_jacobian_into": "(const double *x, const double *f, const double *port, "
                                   "const double *p, double *acc, double *out)",
    "observables_jacobian_into": "(const double *x, const double *p, double *out)",
    "port_forces_jacobian_into": "(const double *x, const double *port, const double *p, "
                                 "double *out)",
}


def jacobian_equations(d) -> dict:
    """Function name -> its body: Python lines as they are, (name, sympy expression) pairs to print.
    The symbolic work (derivatives, cse), done once for both printers."""
    return {"accelerations_jacobian_into": _accelerations_jacobian_items(d),
            "observables_jacobian_into": _observables_jacobian_items(d),
            "port_forces_jacobian_into": _port_forces_jacobian_items(d)}


def _bodies(items, printer) -> dict:
    """The bodies as Python lines, printed with printer (the kernel's, or its C variant), each angle
    of both a sin and a cos reduced once (equations.share_sincos)."""
    return {name: equations.share_sincos([item if isinstance(item, str) else f"    {item[0]} = {printer.doprint(item[1])}"
                                          for item in body]) for name, body in items.items()}


def _called(lines) -> list:
    return sorted({name for line in lines for name in re.findall(r"([A-Za-z_]\w*)\(", line.split(" = ", 1)[1])})


def generate_py(items) -> str:
    bodies = _bodies(items, equations.KernelPrinter())
    functions = _called(line for body in bodies.values() for line in body)
    lines = [
        "# GENERATED by shearer_codegen.codegen_jacobian from shearer_codegen/derivation.py: do not edit.",
        "# Regenerate with:  python -m shearer_codegen.codegen",
        f"# source-hash: {source_hash()}",
        f"# sympy-version: {sp.__version__}",
        '"""Exact partial derivatives of the kernel\'s accelerations, observables and port forces (generated;',
        'see shearer_codegen.codegen_jacobian). The kernel\'s own functions (as its printer names them)."""',
        f"from ._kernel import {', '.join(functions)}",
        "",
        f"COLUMNS = {COLUMNS!r}",
        "",
    ]
    for name, body in bodies.items():
        args, doc = _DOCS[name]
        lines += ["", f"def {name}{args}:", f'    """{doc[0]}'] + [f"    {text}" for text in doc[1:]]
        lines[-1] += '"""'
        lines += body + [""]
    return "\n".join(lines[:-1]) + "\n"


# shearer_core/jacobian.py's functions as API: _jacobian.h's names.
JACOBIAN_EXPORTS = {name: Export(f"shearer_{name}", scalars={"external": "int"})
                    for name in ("derivatives", "state_jacobian", "output_jacobian")}
JACOBIAN_FUNCTIONS = ("_port_of", *JACOBIAN_EXPORTS)


def _wrappers(prototypes=None) -> list:
    """shearer_core/jacobian.py's functions translated (shearer_codegen.subset_c), after _dostep.c in
    one translation unit (its functions and constants known, none printed twice)."""
    from shearer_core import jacobian

    known, printed = codegen_c.dostep_scope()
    known.update({name: Signature("void", tuple("const" in part for part in signature.strip("()").split(", ")))
                  for name, signature in _C_SIGNATURES.items()})
    return libm.module_c_lines(jacobian.__file__, externals=known, functions=JACOBIAN_FUNCTIONS, values=vars(jacobian),
                               printed=printed, exports=JACOBIAN_EXPORTS, prototypes=prototypes)


def _banner():
    return ["/* GENERATED by shearer_codegen.codegen_jacobian from shearer_codegen/derivation.py and "
            "shearer_core/jacobian.py: do not edit.",
            "   Regenerate with:  python -m shearer_codegen.codegen",
            f"   source-hash: {source_hash()}  sympy-version: {sp.__version__} */"]


def generate_c(items) -> str:
    """_jacobian.c: the doStep's translation unit (_dostep.c: the printed libm, the kernel, the effective
    parameters) extended by the derivatives, so that the native FMU compiles each once."""
    printer = equations.c_printer()
    lines = _banner() + [
        "/* Exact partial derivatives of the shearer's state derivatives and outputs: the assignments of",
        "   shearer_core/_jacobian.py printed as C, and shearer_core/jacobian.py. API: _jacobian.h.",
        "   One translation unit with the doStep: _dostep.c's libm, kernel and effective parameters, once. */",
        '#include "_dostep.c"',
        '#include "_jacobian.h"',
        "",
    ]
    for name, body in _bodies(items, printer).items():
        lines += equations.c_function(f"static void {name}{_C_SIGNATURES[name]}", body)
    return "\n".join(lines + _wrappers())


def generate_h() -> str:
    from shearer_core import dostep

    prototypes = {}
    _wrappers(prototypes)
    api = {name: codegen_c.wrapped(prototypes[name]) for name in JACOBIAN_EXPORTS}   # _jacobian.c's declarations
    lines = _banner() + [
        "/* Exact partial derivatives of the shearer's state derivatives and outputs (shearer_core/jacobian.py,",
        "   translated: the same bits). x: the 10 states u w theta phi1 phi2 and their rates; inputs:",
        "   SHEARER_JACOBIAN_N_INPUTS values f1..f4 F_cyl1 F_cyl2 K_cyl1 C_cyl1 K_cyl2 C_cyl2 tau_arm1 tau_arm2",
        "   (shearer_core.dostep.INPUTS);",
        "   p: the parameters as given (k3 k4 c3 c4 are taken as 0 when external_hydraulics, as by doStep).",
        "   Matrices are row-major: d(row i)/d(column k) at [n_columns * i + k].",
        "   ref: NULL, the impedance port acts about the strokes of x itself (a communication point, Model",
        "   Exchange: F_port = F_cyl, so the K_cyl/C_cyl columns and dF_hyd/dx are 0); or the 4 strokes",
        "   s_k1 s_dot_k1 s_k2 s_dot_k2 it acts about, held (inside a co-simulation step started there). */",
        "#ifndef SHEARER_JACOBIAN_H",
        "#define SHEARER_JACOBIAN_H",
        "",
        f"#define SHEARER_JACOBIAN_N_STATES 10",
        f"#define SHEARER_JACOBIAN_N_INPUTS {dostep.N_INPUTS}",
        f"#define SHEARER_JACOBIAN_N_OUTPUTS {dostep.N_OUTPUTS}   /* stepper.OUTPUT_NAMES: x, then OBSERVABLES */",
        "",
        "/* dx = x' = (qd, qdd) (10): the kernel's accelerations, with the port as doStep's RK4 applies it. */",
        api["derivatives"],
        "/* dx as shearer_derivatives (the same bits), dfdx = dx'/dx (10 x 10),",
        "   dfdu = dx'/dinputs (10 x SHEARER_JACOBIAN_N_INPUTS; columns 4..9 are 0 unless external_hydraulics,",
        "   10, 11 (tau_arm1, tau_arm2) act either way). */",
        api["state_jacobian"],
        "/* dydx = doutputs/dx (SHEARER_JACOBIAN_N_OUTPUTS x 10), dydu = doutputs/dinputs (.. x N_INPUTS): the",
        "   outputs of shearer_outputs (ref NULL) or of a doStep's end state (ref: the strokes at its start). */",
        api["output_jacobian"],
        "",
        "#endif",
    ]
    return "\n".join(lines) + "\n"


def generate_all(d=None) -> dict:
    items = jacobian_equations(derivation.derive() if d is None else d)
    return {JACOBIAN_PY: generate_py(items), JACOBIAN_C: generate_c(items), JACOBIAN_H: generate_h()}


def write(d=None) -> list:
    texts = generate_all(d)
    for path, text in texts.items():
        path.write_text(text)
    return list(texts)


def committed_hash(path) -> str | None:
    for line in Path(path).read_text().splitlines()[:4]:
        if "source-hash: " in line:
            return line.split("source-hash: ", 1)[1].split()[0]
    return None


def is_fresh(d=None) -> bool:
    paths = (JACOBIAN_PY, JACOBIAN_C, JACOBIAN_H)
    if not all(p.is_file() for p in paths) or any(committed_hash(p) != source_hash() for p in paths):
        return False
    return all(path.read_text() == text for path, text in generate_all(d).items())
