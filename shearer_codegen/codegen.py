"""Generate the numeric kernel from the symbolic derivation (development only).

    python -m shearer_codegen.codegen          # rewrite shearer_core/_kernel.py, _dostep.c/.h, _jacobian.py/.c/.h
    python -m shearer_codegen.codegen --check  # exit 1 if a committed file is stale

The kernel is plain Python on scalars (common subexpressions eliminated, an
unrolled LDL^T solve of the symmetric positive-definite mass matrix, math.sqrt,
and sin and cos of its own: shearer_codegen.libm prints them into it, and into
the C, so that no platform's libm shapes a bit), so it runs without numpy per
call and compiles unchanged with numba.
Its header records a hash of the derivation's sources: a test fails when the
committed kernel no longer matches them.
"""
from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import sympy as sp

from . import derivation, equations, libm
from .equations import (OBSERVABLES, KernelPrinter, accelerations_equations, cse, emit_assignments,
                        observables_lines, port_forces_lines, port_strokes_lines, share_sincos, solve_lines,
                        state_lengths_lines, unpack_lines)
from shearer_core.params import field_names

KERNEL_PATH = Path(__file__).resolve().parent.parent / "shearer_core" / "_kernel.py"
_SOURCES = (Path(derivation.__file__), Path(__file__), Path(equations.__file__), Path(libm.__file__), libm.SOURCE)


def source_hash() -> str:
    """Hash of what the kernel is made from: the derivation, this generator and
    the parameter order (the rest of params.py does not shape the kernel)."""
    digest = hashlib.sha256()
    for path in _SOURCES:
        digest.update(path.read_bytes())
    digest.update(repr(field_names()).encode())
    return digest.hexdigest()[:16]


def _accelerations_source(d, printer):
    pairs, names = accelerations_equations(d)
    lines = [
        "def accelerations_into(x, f, port, p, out):",
        '    """Write qdd = M(q)^-1 rhs(q, qd, f, port) into out[0:5].',
        "",
        "    x: the state, q = u, w, theta, phi1, phi2 (m, rad) then qd, their rates; f: drum loads f1..f4 (N);",
        "    port: the hydraulic port, 10 values (all zero for the internal hydraulics):",
        "    F_cyl1 F_cyl2 (N), K_cyl1 C_cyl1 K_cyl2 C_cyl2 (N/m, N.s/m), s_k1 s_dot_k1",
        "    s_k2 s_dot_k2 (m, m/s, the strokes at the step's start); the force along",
        "    cylinder i is F_cyl_i + K_cyl_i (s - s_k_i) + C_cyl_i (s_dot - s_dot_k_i);",
        "    then tau_arm1 tau_arm2 (N m, about +z), the drives' reaction torques on the arms.",
        "    p: parameters in ShearerParams field order.",
        '    """',
    ]
    lines += unpack_lines(d, with_loads=True)
    lines += emit_assignments(printer, pairs)
    lines += solve_lines(names)
    return lines



def _strokes_source(d, printer):
    return ["def port_strokes_into(x, p, out):",
            '    """Write the cylinder strokes and rates s3, s3_dot, s4, s4_dot (m, m/s) into out[0:4]',
            '    (computed exactly as accelerations_into computes them for the port)."""',
            *port_strokes_lines(d, printer)]



def _port_forces_source(d, printer):
    return ["def port_forces_into(x, port, p, out):",
            '    """Write the forces F_port1, F_port2 (N, along the cylinders, pushing them longer) that',
            '    the port applies at state x, as accelerations_into applies them, into out[0:2]."""',
            *port_forces_lines(d, printer)]


def _observables_source(d, printer):
    lines = [
        "def observables_into(x, p, out):",
        '    """Write OBSERVABLES (element deformations and rates, drum displacements',
        '    from rest and velocities, kinetic and potential energy, element forces) into out."""',
    ]
    return lines + observables_lines(d, printer)


def _state_lengths_source(d, printer):
    return ["def state_lengths_into(x, p, out):",
            '    """Write s1..s4 (m: the walking springs\' deformations, the cylinders\' strokes), the first',
            '    four OBSERVABLES, into out[0:4]: what the state check reads, without the rest."""',
            *state_lengths_lines(d, printer)]


def _points_source(d, printer):
    names = list(d.points)
    exprs = [c for name in names for c in d.points[name]]
    replacements, reduced = cse(exprs, "t")
    lines = [
        "def points_into(q, p, out):",
        '    """Write the world (x, y) of each POINTS entry into out[2k], out[2k + 1] (m)."""',
    ]
    lines += [f"    {sym} = q[{i}]" for i, sym in enumerate(d.q)]
    lines += [f"    {sym} = p[{i}]" for i, sym in enumerate(d.params)]
    lines += emit_assignments(printer, list(replacements))
    lines += [f"    out[{i}] = {printer.doprint(e)}" for i, e in enumerate(reduced)]
    return names, lines


def generate(d=None) -> str:
    """The full text of the kernel module (of derivation d, default derivation.derive())."""
    d = derivation.derive() if d is None else d
    printer = KernelPrinter()
    header = [
        "# GENERATED by shearer_codegen.codegen from shearer_codegen/derivation.py: do not edit.",
        "# Regenerate with:  python -m shearer_codegen.codegen",
        f"# source-hash: {source_hash()}",
        f"# sympy-version: {sp.__version__}",
        '"""Numeric kernel of the 5-DOF shearer model (generated; see shearer_codegen.derivation)."""',
        "from math import sqrt",
        "",
        *libm.python_lines(),
        "",
        "",
        f"PARAMETERS = {tuple(field_names())!r}",
        f"PORT = {tuple(str(sym) for sym in d.port)!r}",
        f"OBSERVABLES = {OBSERVABLES!r}",
        "",
        "",
    ]
    point_names, point_lines = _points_source(d, printer)
    header.insert(-2, f"POINTS = {tuple(point_names)!r}")
    functions = (_accelerations_source(d, printer), _strokes_source(d, printer), _port_forces_source(d, printer),
                 _observables_source(d, printer), _state_lengths_source(d, printer), point_lines)
    body = [line for function in functions for line in ["", ""] + share_sincos(function)][2:]
    return "\n".join(header + body) + "\n"


def committed_header_hash(path: Path = KERNEL_PATH) -> str | None:
    for line in path.read_text().splitlines()[:5]:
        if line.startswith("# source-hash: "):
            return line.split(": ", 1)[1].strip()
    return None


def main(argv=None) -> int:
    """Regenerate (or with --check, verify) _kernel.py and the doStep C, _dostep.c/.h."""
    from . import codegen_c, codegen_jacobian

    argv = sys.argv[1:] if argv is None else argv
    if "--check" in argv:
        fresh = committed_header_hash() == source_hash() and KERNEL_PATH.read_text() == generate()
        print("kernel is fresh" if fresh else f"{KERNEL_PATH} is stale: regenerate it")
        c_fresh = codegen_c.dostep_is_fresh()
        print("doStep C is fresh" if c_fresh else f"{codegen_c.DOSTEP_C} / .h are stale: regenerate them")
        j_fresh = codegen_jacobian.is_fresh()
        print("Jacobian is fresh" if j_fresh else f"{codegen_jacobian.JACOBIAN_PY} / .c / .h are stale: regenerate them")
        return 0 if fresh and c_fresh and j_fresh else 1
    KERNEL_PATH.write_text(generate())
    print(f"wrote {KERNEL_PATH}")
    for path in codegen_c.write_dostep() + codegen_jacobian.write():
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
