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
