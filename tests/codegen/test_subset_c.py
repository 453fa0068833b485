"""The subset's translator (shearer_codegen.subset_c): what integrator.py's RK4 needs of it (arrays
passed and pointed into, rows of a 2-D scratch, slices, void calls) as C, const where nothing is
written, and a refusal of what C would read differently."""
from __future__ import annotations

import ast
import re
import textwrap

import pytest

from shearer_codegen import codegen_c, subset_c
from shearer_codegen.codegen_c import DOSTEP_C
from shearer_codegen.codegen_jacobian import JACOBIAN_C


def _c(source, row_width="COLS", functions=None):
    return "\n".join(subset_c.translate(ast.parse(textwrap.dedent(source)).body, dict(functions or {}), row_width))


def test_an_array_is_const_unless_written_through_itself_a_pointer_or_a_callee():
    text = _c('''
        def fill(out: list, value: float) -> None:
            out[0] = value

        def copy(src: list, dst: list, via: list) -> None:
            alias: list = via
            alias[1] = src[0]
            fill(dst, src[1])
        ''')
    assert "static void fill(double *out, double value)" in text
    assert "static void copy(const double *src, double *dst, double *via)" in text
    assert "    double *alias;" in text and "    alias = via;" in text


def test_rows_slices_and_choices_become_pointer_arithmetic():
    text = _c('''
        def f(x: list, y: list, work: rows, k: int) -> None:
            row: list = x if k == 0 else work[k + 1]
            work[2][3] = row[0] + y[5:10][0]
        ''', functions={})
    assert "row = (k == 0 ? x : (work + (k + 1) * COLS));" in text
    assert "(work + 2 * COLS)[3] = (row[0] + (y + 5)[0]);" in text


def test_ordered_comparisons_of_doubles_are_quiet_and_math_isfinite_is_c99s():
    """C's < raises FE_INVALID on a NaN (Python's does not): doubles compare through isless & co;
    ints and == stay operators."""
    text = _c('''
        def f(a: float, b: float, n: int) -> int:
            if not math.isfinite(a) or a == b:
                return 0
            if a < b and a >= 2.0 * b and n > 3:
                return 1
            return 2
        ''')
    assert "if ((!isfinite(a)) || (a == b)) {" in text
    assert "if (isless(a, b) && isgreaterequal(a, (2.0 * b)) && (n > 3)) {" in text


def test_a_tuple_return_writes_through_result_pointers_and_its_call_unpacks_into_declared_names():
    """libm_source.py's reduction returns (n, y_hi, y_lo) and sincos (s, c): C has no tuples, so the
    elements go out through pointers after the parameters, a call into the unpacked names' addresses."""
    text = _c('''
        def split(x: float) -> tuple[int, float]:
            if x < 0.0:
                return 0, x
            return int(x), x - float(int(x))

        def again(x: float) -> tuple[int, float]:
            return split(x)

        def whole(x: float) -> float:
            n: int
            r: float
            n, r = again(x)
            return float(n) + r
        ''')
    assert "static void split(double x, long long *result_0, double *result_1)" in text
    assert "        *result_0 = 0;\n        *result_1 = x;\n        return;" in text
    assert "    split(x, result_0, result_1);\n    return;" in text
    assert "    long long n;\n    double r;\n    again(x, &n, &r);" in text


@pytest.mark.parametrize("source, words", [
    ("def f(x: float) -> tuple[float, float]:\n    return x\n", "return 2 values"),
    ("def f(x: float) -> tuple[float, int]:\n    return x, x\n", "not the int"),
    ("def g(x: float) -> tuple[float, float]:\n    return x, x\n"
     "def f(x: float) -> float:\n    return g(x)\n", "a tuple function's call"),
    ("def g(x: float) -> tuple[float, float]:\n    return x, x\n"
     "def f(x: float) -> float:\n    a: float\n    b: int\n    a, b = g(x)\n    return a\n", "not declared as"),
    ("def g(x: float) -> tuple[float, int]:\n    return x, 1\n"
     "def f(x: float) -> tuple[float, float]:\n    return g(x)\n", "other types"),
    ("def f(x: float) -> float:\n    a: float\n    b: float\n    a, b = x\n    return a\n", "unpack only"),
])
def test_a_tuple_the_c_could_not_hold_faithfully_is_refused(source, words):
    with pytest.raises(ValueError, match=words):
        _c(source, row_width=None)


@pytest.mark.parametrize("source, words", [
    ("def f(x: list) -> None:\n    y: list = x[::2]\n", "slice"),
    ("def f(work: rows) -> None:\n    work[0][0] = 1.0\n", "row_width"),
    ("def f(a: float, b: float, c: float) -> int:\n    return a < b < c\n", "chained"),
    ("def f(x: list) -> None:\n    g(x)\n", "not a function"),
    ("def f(x: float) -> float:\n    return x ** 2\n", "no C"),
])
def test_what_c_would_read_differently_is_refused(source, words):
    with pytest.raises(ValueError, match=words):
        _c(source, row_width=None)


def test_the_dostep_c_holds_integrators_rk4_translated_and_no_hand_written_copy():
    """The RK4 in _dostep.c is integrator.py's functions as the translator prints them, the effective
    parameters and the state check dostep.py's: each is defined once, from that source (the
    hand-written templates are gone), and _jacobian.c has no copy."""
    text = DOSTEP_C.read_text()
    translated = codegen_c.translated_c(codegen_c.DOSTEP_RK4_FUNCTIONS, codegen_c.DOSTEP_FUNCTIONS)
    assert "/* integrator.py:" in translated and "/* dostep.py:" in translated
    assert translated in text
    for name in ("derivative_into", "rk4_step", "held_rows", "advance_held", "effective_params", "state_code"):
        definition = re.compile(rf"^static \w+(?: \w+)? {name}\(", re.M)
        assert len(definition.findall(text)) == 1, name
        assert not definition.search(JACOBIAN_C.read_text()), name   # _dostep.c's, included


def _defined_functions(text):
    """The names of the C functions a source defines (a declaration line, then "{")."""
    lines = text.splitlines()
    return [re.match(r"^(?:static )?\w+(?: \w+)? \*?(\w+)\(", line).group(1)
            for line, after in zip(lines, lines[1:])
            if after == "{" and re.match(r"^(?:static )?\w+(?: \w+)? \*?\w+\(", line)]


def test_every_c_function_of_the_generated_units_is_printed_from_python():
    """No hand-written C restates a Python function: each function _dostep.c and _jacobian.c define
    is the printed libm (libm_source.py), a kernel function (the derivation), a generated Jacobian
    (the same), or a function of integrator.py, dostep.py or jacobian.py translated, under its C name."""
    from shearer_codegen import codegen_jacobian, libm
    from shearer_codegen.subset_c import c_name
    from shearer_core import dostep, integrator, jacobian

    def python_functions(module, exports):
        tree = ast.parse(open(module.__file__).read())
        return {exports[node.name].name if node.name in exports else c_name(node.name)
                for node in tree.body if isinstance(node, ast.FunctionDef)}

    printed = set(libm.function_names()) | set(codegen_c.KERNEL_SIGNATURES) | set(codegen_jacobian._C_SIGNATURES)
    translated = (python_functions(integrator, codegen_c.BENCH_EXPORTS)
                  | python_functions(dostep, codegen_c.DOSTEP_EXPORTS)
                  | python_functions(jacobian, codegen_jacobian.JACOBIAN_EXPORTS))
    for path in (DOSTEP_C, JACOBIAN_C):
        defined = _defined_functions(path.read_text())
        assert len(defined) >= 7 and len(set(defined)) == len(defined), path.name
        assert not [name for name in defined if name not in printed | translated], path.name
    exported = {export.name for export in [*codegen_c.DOSTEP_EXPORTS.values(), *codegen_jacobian.JACOBIAN_EXPORTS.values()]}
    assert exported <= set(_defined_functions(DOSTEP_C.read_text()) + _defined_functions(JACOBIAN_C.read_text()))


def test_the_api_forms_exports_longs_optional_arrays_callbacks_tables_and_row_widths():
    """What dostep.py's API needs: a function under its C name with the API's int types, an index
    array of C long, an optional array (None: NULL), a callback with its env, a 2-D table, rows of
    a constant width, op=, Python's max and math.ceil."""
    source = textwrap.dedent('''
        SLOTS = ((4, 5), (6, 8))
        WIDTH = 3

        def pick(d: list, out: rows[WIDTH], where: longs, n: int) -> int:
            if d is None:
                return 0
            where[0] = SLOTS[1][0]
            out[2][1] = max(1.0, abs(d[0]))
            n += math.ceil(d[1])
            return n

        def run(source: stage_source, x: list, where: longs) -> int:
            return source(0.5, x, where)
        ''')
    prototypes = {}
    callbacks = {"stage_source": ("my_source", subset_c.Signature("int", (None, False, False)))}
    text = "\n".join(subset_c.translate(ast.parse(source).body, {}, "COLS", exports={
        "pick": subset_c.Export("api_pick", returns="int", scalars={"n": "long"})}, callbacks=callbacks,
        prototypes=prototypes))
    assert "int api_pick(const double *d, double *out, long *where, long n)" in text
    assert "static const int SLOTS[2][2] = {{4, 5}, {6, 8}};" in text and "where[0] = SLOTS[1][0];" in text
    assert "if (d == 0) {" in text
    assert "(out + 2 * 3)[1] = (isgreater(fabs(d[0]), 1.0) ? fabs(d[0]) : 1.0);" in text
    assert "n = (n + ((long long)ceil(d[1])));" in text
    assert "static long long run(my_source source, void *source_env, double *x, long *where)" in text
    assert "return source(source_env, 0.5, x, where);" in text
    assert prototypes["pick"] == "int api_pick(const double *d, double *out, long *where, long n);"


@pytest.mark.parametrize("source, words", [
    ("def f(a: float) -> int:\n    return a is None\n", "array is None"),
    ("def f(a: float, b: float) -> float:\n    return max(a, g(b))\n", "evaluated twice"),
    ("def f(a: int, b: int) -> float:\n    return a / b\n", "with a float"),
])
def test_what_the_api_forms_would_mistranslate_is_refused(source, words):
    with pytest.raises(ValueError, match=words):
        _c(source, functions={"g": subset_c.Signature("double", (None,))})
