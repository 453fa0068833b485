"""Print the kernel's own sin and cos (shearer_codegen/libm_source.py) into the Python
kernel and, translated statement for statement, into the C (development only).

`python_lines()`: the constants and functions of libm_source.py as they are written,
for shearer_core/_kernel.py, and LIBM_FUNCTIONS (their names in definition order, callees
first: shearer_core.backend compiles them in that order for numba).
`c_lines(roots)`: the same as C (shearer_codegen.subset_c, the subset's translator): static const
tables, static functions (those roots call: `called(text)`, the ones a C text calls).
`FUNCTIONS`: the names the kernel calls (sympy's sin, cos); `SINCOS`: the one it calls for both.
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

from .subset_c import Signature, translate

SOURCE = Path(__file__).with_name("libm_source.py")
FUNCTIONS = {"sin": "shearer_sin", "cos": "shearer_cos"}
SINCOS = "shearer_sincos"   # (sin(x), cos(x)) of one reduction: equations.share_sincos calls it

_NOTICE = """\
The kernel's own sin and cos (shearer_codegen/libm_source.py, printed by shearer_codegen.libm):
fdlibm's algorithms and coefficients in plain IEEE double arithmetic, the same bits everywhere.
====================================================
Copyright (C) 1993 by Sun Microsystems, Inc. All rights reserved.

Developed at SunPro, a Sun Microsystems, Inc. business.
Permission to use, copy, modify, and distribute this
software is freely granted, provided that this notice
is preserved.
===================================================="""

def _module():
    text = SOURCE.read_text()
    return text, ast.parse(text)


def _body(tree):
    """The module's statements without its docstring."""
    body = list(tree.body)
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        body = body[1:]
    return body


def function_names() -> tuple:
    return tuple(node.name for node in _body(_module()[1]) if isinstance(node, ast.FunctionDef))


def python_lines() -> list:
    """libm_source.py's constants and functions, verbatim, for the Python kernel."""
    text, tree = _module()
    lines = [f"# {line}".rstrip() for line in _NOTICE.splitlines()]
    lines += text.splitlines()[_body(tree)[0].lineno - 1:]     # with its comments
    lines += ["", f"LIBM_FUNCTIONS = {function_names()!r}"]
    return lines


def called(text: str) -> set:
    """The kernel's libm functions (FUNCTIONS, SINCOS) that C text calls."""
    return {name for name in (*FUNCTIONS.values(), SINCOS) if re.search(rf"\b{name}\(", text)}


def reachable(roots) -> set:
    """The names of libm_source.py's functions among roots and those they call, transitively."""
    calls = {node.name: {c.func.id for c in ast.walk(node) if isinstance(c, ast.Call) and isinstance(c.func, ast.Name)}
             for node in _body(_module()[1]) if isinstance(node, ast.FunctionDef)}
    kept, pending = set(), list(roots)
    while pending:
        name = pending.pop()
        if name in calls and name not in kept:
            kept.add(name)
            pending += calls[name]
    return kept


def c_lines(roots=None) -> list:
    """libm_source.py as C: its constants as static const, its functions static; with roots (names),
    only those and the functions they call (an unused static function is a C warning)."""
    _, tree = _module()
    body = _body(tree)
    if roots is not None:
        kept = reachable(roots)
        body = [node for node in body if not isinstance(node, ast.FunctionDef) or node.name in kept]
    lines = ["/* " + _NOTICE.replace("\n", "\n   ") + " */"]
    return lines + translate(body, {}) + [""]


def module_c_lines(path, externals=None, functions=None, row_width=None, values=None, printed=None,
                   **options) -> list:
    """Another module of the subset (shearer_core/cutting_picks.py, integrator.py, dostep.py) as C,
    to follow c_lines()'s in the same translation unit: it may import libm_source.py's functions
    (from the kernel, where they are printed) and externals (name -> subset_c.Signature: C
    functions printed before it, the kernel's; the translated ones are added to it) and call
    them; its docstring becomes a comment.
    functions: the names of the functions to translate (default all; their callees among them);
    row_width, values (the module's namespace: its computed and imported constants), printed and
    options (exports, callbacks, prototypes): see subset_c.translate."""
    tree = ast.parse(Path(path).read_text())
    known = {name: Signature("double", (None,)) for name in FUNCTIONS.values()}
    known.update(externals or {})
    body = []
    for node in _body(tree):
        if isinstance(node, ast.ImportFrom) and values is None:
            if node.module == "__future__":
                continue
            unknown = [alias.name for alias in node.names if alias.name not in known or alias.asname]
            if unknown:
                raise ValueError(f"no C for the import of {', '.join(unknown)} (only {', '.join(known)})")
            continue
        if functions is not None and isinstance(node, ast.FunctionDef) and node.name not in functions:
            continue
        body.append(node)
    docstring = ast.get_docstring(tree)
    lines = [f"/* {Path(path).name}: {docstring.splitlines()[0]} */"] if docstring else []
    lines += translate(body, known, row_width, values, printed, **options) + [""]
    if externals is not None:   # for a module translated next into the same unit
        externals.update(known)
    return lines
