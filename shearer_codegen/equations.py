"""The equations as assignments, and the printing the three printers share (development only).

From the derivation (shearer_codegen.derivation), the kernel's functions as (name, sympy
expression) assignments after cse, the unrolled LDL^T solve, and the unpacking of the kernel's
arguments: `accelerations_equations`, `port_strokes_lines`, `port_forces_lines`,
`observables_lines`. `KernelPrinter` prints them as Python (the kernel's own sin and cos,
shearer_codegen.libm.FUNCTIONS); `c_printer()` and `c_statement`/`c_function` as C. Over this
module: `codegen` (shearer_core/_kernel.py), `codegen_c` (_dostep.c/.h, the benchmark C) and
`codegen_jacobian` (_jacobian.py/.c/.h); none of them imports another's private names.
"""
from __future__ import annotations

import re

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

from . import libm

# Order of the values that `observables_into` writes; result columns and FMU
# outputs use these names.
OBSERVABLES = (
    "s1", "s2", "s3", "s4",
    "s1_dot", "s2_dot", "s3_dot", "s4_dot",
    "drum1_x", "drum1_y", "drum2_x", "drum2_y",
    "drum1_vx", "drum1_vy", "drum2_vx", "drum2_vy",
    "E_kin", "E_pot",
    "F_walk1", "F_walk2", "F_hyd1", "F_hyd2",
    "F_trac1", "F_trac2",
)


class KernelPrinter(PythonCodePrinter):
    """Python printer with a bare `sqrt`, the kernel's own sin and cos (libm.FUNCTIONS)
    and multiplications for small powers."""

    def __init__(self):
        super().__init__({"fully_qualified_modules": False, "standard": "python3"})

    def _print_sin(self, expr):
        return f"{libm.FUNCTIONS['sin']}({self._print(expr.args[0])})"

    def _print_cos(self, expr):
        return f"{libm.FUNCTIONS['cos']}({self._print(expr.args[0])})"

    def _print_Pow(self, expr, rational=False):
        base, exp = expr.base, expr.exp
        b = self.parenthesize(base, sp.printing.precedence.PRECEDENCE["Mul"] + 1)
        if exp == 2:
            return f"{b}*{b}"
        if exp == 3:
            return f"{b}*{b}*{b}"
        if exp == -1:
            return f"1.0/{b}"
        if exp == -2:
            return f"1.0/({b}*{b})"
        if exp == sp.Rational(1, 2):
            return f"sqrt({self._print(base)})"
        if exp == sp.Rational(-1, 2):
            return f"1.0/sqrt({self._print(base)})"
        if exp == sp.Rational(3, 2):
            return f"{b}*sqrt({self._print(base)})"
        if exp == sp.Rational(-3, 2):
            return f"1.0/({b}*sqrt({self._print(base)}))"
        return super()._print_Pow(expr, rational)

    def _print_Mul(self, expr):
        # sympy prints a lone denominator without parentheses (a/b**2); printed as a product
        # (b*b) it would divide by b once. Parenthesize it then; every other product prints as before.
        text = super()._print_Mul(expr)
        den = [f for f in sp.Mul.make_args(expr.as_coeff_Mul()[1])
               if f.is_commutative and f.is_Pow and f.exp.is_Rational and f.exp.is_negative]
        if len(den) == 1 and den[0].exp in (-2, -3, sp.Rational(-3, 2)):
            b = self.parenthesize(sp.Pow(den[0].base, -den[0].exp, evaluate=False),
                                  sp.printing.precedence.precedence(expr))
            assert text.endswith("/" + b), text
            text = f"{text[:-len(b)]}({b})"
        return text

    def _print_Rational(self, expr):
        return f"{float(expr.p) / float(expr.q)!r}"

    def _print_Integer(self, expr):
        return f"{float(expr.p)!r}"



_TRIG_CALL = re.compile(rf"\b({libm.FUNCTIONS['sin']}|{libm.FUNCTIONS['cos']})\((\w+)\)")


def share_sincos(lines) -> list:
    """A function's body lines with each angle (a name) whose sin and cos it both takes reduced
    once: `s, c = shearer_sincos(a)` before the first line that takes either, and sin(a), cos(a)
    then read as s, c everywhere (the same bits: sincos gives shearer_sin's and shearer_cos's).

    s and c are the names of lines `s = shearer_sin(a)`, `c = shearer_cos(a)` where the cse made
    them (those lines go; another group's line of the same call becomes a copy), else sin_a, cos_a.
    Only the calls' text changes, so no sum or product is reordered."""
    sin, cos = libm.FUNCTIONS["sin"], libm.FUNCTIONS["cos"]
    taken = {}
    for line in lines:
        for function, angle in _TRIG_CALL.findall(line):
            taken.setdefault(angle, set()).add(function)
    both = [angle for angle, functions in taken.items() if functions == {sin, cos}]
    names = {}
    for line in lines:     # the cse's own names for the calls, where a line is the call alone
        match = re.match(rf"^    (\w+) = ({sin}|{cos})\((\w+)\)$", line)
        if match and match.group(3) in both:
            names.setdefault((match.group(2), match.group(3)), match.group(1))
    words = set(re.findall(r"\w+", "\n".join(lines)))
    for angle in both:
        for function, prefix in ((sin, "sin"), (cos, "cos")):
            if (function, angle) not in names:
                assert f"{prefix}_{angle}" not in words, f"{prefix}_{angle} is taken"
                names[function, angle] = f"{prefix}_{angle}"
    out, reduced = [], set()
    for line in lines:
        calls = [(function, angle) for function, angle in _TRIG_CALL.findall(line) if angle in both]
        for angle in dict.fromkeys(angle for _, angle in calls):
            if angle not in reduced:
                assert line.startswith("    ") and not line.startswith("     "), line
                out.append(f"    {names[sin, angle]}, {names[cos, angle]} = {libm.SINCOS}({angle})")
                reduced.add(angle)
        if calls and line.split(" = ", 1)[0] == f"    {names[calls[0]]}":
            continue      # the call's own line: sincos assigned its name
        out.append(_TRIG_CALL.sub(lambda m: names[m.group(1), m.group(2)] if m.group(2) in both else m.group(0),
                                  line))
    return out


def emit_assignments(printer, pairs, indent="    "):
    return [f"{indent}{name} = {printer.doprint(expr)}" for name, expr in pairs]


def ldlt_solve_lines(n, entry, zero, rhs_names, out="out", indent="    "):
    """Unrolled LDL^T factorization and solve of a symmetric n x n system.

    entry(i, j) -> name of matrix entry (i >= j); zero(i, j) -> True where the
    entry is structurally zero, so its terms are skipped.
    """
    lines = []
    lzero = {}
    for j in range(n):
        terms = [f"l{j}{k}*l{j}{k}*d{k}" for k in range(j) if not lzero[(j, k)]]
        lines.append(f"{indent}d{j} = {entry(j, j)}" + "".join(f" - {t}" for t in terms))
        for i in range(j + 1, n):
            terms = [f"l{i}{k}*l{j}{k}*d{k}" for k in range(j)
                     if not lzero[(i, k)] and not lzero[(j, k)]]
            lzero[(i, j)] = zero(i, j) and not terms
            if lzero[(i, j)]:
                continue
            a = "0.0" if zero(i, j) else entry(i, j)
            lines.append(f"{indent}l{i}{j} = ({a}" + "".join(f" - {t}" for t in terms) + f")/d{j}")
    for i in range(n):
        terms = [f"l{i}{k}*y{k}" for k in range(i) if not lzero[(i, k)]]
        lines.append(f"{indent}y{i} = {rhs_names[i]}" + "".join(f" - {t}" for t in terms))
    for i in reversed(range(n)):
        terms = [f"l{k}{i}*x{k}" for k in range(i + 1, n) if not lzero[(k, i)]]
        lines.append(f"{indent}x{i} = y{i}/d{i}" + "".join(f" - {t}" for t in terms))
    lines += [f"{indent}{out}[{i}] = x{i}" for i in range(n)]
    return lines


def unpack_lines(d, with_loads, with_port=None, with_rates=True):
    """Unpack the state x (q then qd: 10 values; q alone without rates), (f), (port) and p into the
    kernel's names; the port comes with the loads by default. One array for the state: numba
    counts a reference to every slice it makes, and a per-derivative x[0:5], x[5:10] cost about
    7 % of an RK4 step."""
    lines = [f"    {sym} = x[{i}]" for i, sym in enumerate(d.q)]
    if with_rates:
        lines += [f"    {sym} = x[{len(d.q) + i}]" for i, sym in enumerate(d.qd)]
    if with_loads:
        lines += [f"    {sym} = f[{i}]" for i, sym in enumerate(d.f)]
    if with_loads if with_port is None else with_port:
        lines += [f"    {sym} = port[{i}]" for i, sym in enumerate(d.port)]
    lines += [f"    {sym} = p[{i}]" for i, sym in enumerate(d.params)]
    return lines


def cse(exprs, prefix):
    replacements, reduced = sp.cse(exprs, symbols=sp.numbered_symbols(prefix), order="canonical")
    return replacements, reduced


def stroke_pairs(d):
    """Assignments of the cylinder strokes and rates s3, s3_dot, s4, s4_dot (one cse group)."""
    replacements, reduced = cse(d.strokes, "ts")
    return list(replacements) + list(zip(d.stroke_symbols, reduced))


def accelerations_equations(d):
    """(name, expression) assignments of the port forces, M's nonzero upper
    triangle and rhs after cse, and the names of M's entries: shared by the
    Python and the C kernel.

    The port forces F_port come first, from the strokes (the same assignments as
    port_strokes_into, so s3 - s_k1 is exactly 0.0 at the step's start); rhs
    takes them as plain values, so K_cyl = C_cyl = 0 gives F_port = F_cyl and
    the held-force kernel's bits.

    The paper's model is one cse group, exactly as without the traction element;
    the element's part of rhs is a second group added after it (rp_i + rq_i),
    so with k5 = k6 = c5 = c6 = 0 it adds 0.0 and changes no bit; the arm torques'
    generalized forces (derivation.rhs_arm) a third, added last (r_i = rs_i + ra_i),
    0.0 with tau_arm1 = tau_arm2 = 0 (a sum of -0.0 becomes +0.0: no other bit can change)."""
    n = 5
    upper = [(i, j) for i in range(n) for j in range(i, n)]
    nonzero = [(i, j) for (i, j) in upper if d.mass_matrix[i, j] != 0]
    exprs = [d.mass_matrix[i, j] for (i, j) in nonzero] + list(d.rhs_paper)
    replacements, reduced = cse(exprs, "t")
    names = {ij: f"M{ij[0]}{ij[1]}" for ij in nonzero}
    pairs = (stroke_pairs(d) if any(e.free_symbols & set(d.stroke_symbols) for e in d.port_forces) else [])
    pairs += list(zip(d.F_port, d.port_forces))
    pairs += list(replacements)
    pairs += [(names[ij], e) for ij, e in zip(nonzero, reduced[:len(nonzero)])]
    arm = list(d.rhs_arm)
    total = [f"rs{i}" if e != 0 else f"r{i}" for i, e in enumerate(arm)]   # before the arm torques
    traction = list(d.rhs_traction)
    if all(e == 0 for e in traction):
        pairs += [(total[i], e) for i, e in enumerate(reduced[len(nonzero):])]
    else:
        pairs += [(f"rp{i}", e) for i, e in enumerate(reduced[len(nonzero):])]
        replacements, reduced = cse(traction, "tr")
        pairs += list(replacements)
        pairs += [(f"rq{i}", e) for i, e in enumerate(reduced) if e != 0]
        pairs += [(total[i], sp.Symbol(f"rp{i}") + sp.Symbol(f"rq{i}") if e != 0 else sp.Symbol(f"rp{i}"))
                  for i, e in enumerate(reduced)]
    # Third group, the arm torques: one term ra_i added to each r_i it reaches (two operands,
    # so the printed order cannot change the bits), 0.0 with both torques 0.
    pairs += [(f"ra{i}", e) for i, e in enumerate(arm) if e != 0]
    pairs += [(f"r{i}", sp.Symbol(f"rs{i}") + sp.Symbol(f"ra{i}")) for i, e in enumerate(arm) if e != 0]
    return pairs, names


def solve_lines(names, n=5):
    return ldlt_solve_lines(
        n, entry=lambda i, j: names[(min(i, j), max(i, j))],
        zero=lambda i, j: (min(i, j), max(i, j)) not in names,
        rhs_names=[f"r{i}" for i in range(n)])


def port_strokes_lines(d, printer):
    lines = unpack_lines(d, with_loads=False)
    lines += emit_assignments(printer, stroke_pairs(d))
    return lines + [f"    out[{i}] = {sym}" for i, sym in enumerate(d.stroke_symbols)]


def state_lengths_lines(d, printer):
    """Assignments of state_lengths_into's body: s1..s4, the first four OBSERVABLES, one cse group
    of their own over x's q and p (the state check reads only these; tests hold them to
    observables_into's bitwise)."""
    replacements, reduced = cse(list(d.deformations), "t")
    lines = unpack_lines(d, with_loads=False, with_rates=False)
    lines += emit_assignments(printer, list(replacements))
    return lines + [f"    out[{i}] = {printer.doprint(e)}" for i, e in enumerate(reduced)]


def port_forces_lines(d, printer):
    lines = unpack_lines(d, with_loads=False, with_port=True)
    lines += emit_assignments(printer, stroke_pairs(d) + list(zip(d.F_port, d.port_forces)))
    return lines + [f"    out[{i}] = {sym}" for i, sym in enumerate(d.F_port)]


def observables_exprs(d):
    """The paper's OBSERVABLES (E_pot without the traction springs), then the
    traction group: its potential energy (added to E_pot) and F_trac1, F_trac2."""
    at_rest = {sym: 0 for sym in d.q}
    displacement = [x - x.subs(at_rest) for x in d.drum_positions]
    paper = (list(d.deformations) + list(d.deformation_rates) + displacement
             + list(d.drum_velocities) + [d.kinetic_energy, d.potential_energy_paper]
             + list(d.element_forces))
    traction = [d.potential_energy_traction] + list(d.traction_forces)
    assert len(paper) + 2 == len(OBSERVABLES)
    return paper, traction


E_POT = OBSERVABLES.index("E_pot")


def observables_lines(d, printer):
    """Assignments of observables_into's body (shared by the Python and the C kernel)."""
    paper, traction = observables_exprs(d)
    replacements, reduced = cse(paper, "t")
    lines = unpack_lines(d, with_loads=False)
    lines += emit_assignments(printer, list(replacements))
    lines += [f"    out[{i}] = {printer.doprint(e)}" for i, e in enumerate(reduced)]
    if all(e == 0 for e in traction):
        return lines + [f"    out[{len(paper) + i}] = 0.0" for i in range(2)]
    # Second group, as in accelerations_into: 0.0 is added to E_pot without the element.
    replacements, reduced = cse(traction, "tr")
    lines += emit_assignments(printer, list(replacements))
    lines.append(f"    out[{E_POT}] = out[{E_POT}] + {printer.doprint(reduced[0])}")
    lines += [f"    out[{len(paper) + i}] = {printer.doprint(e)}" for i, e in enumerate(reduced[1:])]
    return lines


def c_printer():
    """The kernel's printer for C: a power it would print as ** becomes pow()."""

    class CPrinter(KernelPrinter):
        def _print_Pow(self, expr, rational=False):
            text = super()._print_Pow(expr, rational)
            if "**" in text:
                return f"pow({self._print(expr.base)}, {self._print(expr.exp)})"
            return text

    return CPrinter()


_C_FUNCTIONS = {*libm.FUNCTIONS.values(), "sqrt", "pow"}
_STATEMENT = re.compile(r"^    (\w+(?:\[\d+\])?|\w+, \w+) = (.+)$")


def c_statement(line: str) -> str:
    """One `    name = expr` line of the Python kernel as a C statement: the expressions the
    Python printer makes from this model are valid C (`*`, `/`, `+`, `-`, float literals, sqrt,
    the kernel's own sin and cos); anything else is refused rather than mistranslated."""
    match = _STATEMENT.match(line)
    if not match:
        raise ValueError(f"not a kernel assignment: {line!r}")
    target, expr = match.groups()
    sincos = re.fullmatch(rf"{libm.SINCOS}\((\w+)\)", expr)
    if sincos and re.fullmatch(r"\w+, \w+", target):
        s, c = target.split(", ")
        return f"    double {s}, {c};  {libm.SINCOS}({sincos.group(1)}, &{s}, &{c});"
    called = set(re.findall(r"([A-Za-z_]\w*)\s*\(", expr))
    if called - _C_FUNCTIONS or "**" in expr or " if " in expr or "%" in expr:
        raise ValueError(f"no faithful C for {expr!r}")
    return f"    {target} = {expr};" if "[" in target else f"    const double {target} = {expr};"


def c_function(signature, python_lines):
    """A C function of the kernel's assignment lines, without the names it never reads (the
    unpacked arguments a function does not use: no -Wunused-variable; the same bits)."""
    statements, read = [], set()
    for line in reversed([c_statement(line) for line in share_sincos(python_lines)]):
        declared = re.match(r"    const double (\w+) = |    double (\w+), (\w+);  ", line)
        if declared and not set(declared.groups()) & read:
            continue
        read |= set(re.findall(r"[A-Za-z_]\w*", line.split(" = ", 1)[1] if " = " in line else line.split(";  ")[1]))
        statements.append(line)
    return [signature, "{"] + statements[::-1] + ["}", ""]
