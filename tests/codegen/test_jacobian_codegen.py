"""The generated Jacobian files: fresh, the C equal to the Python bit for bit, numba-compilable,
and the printer they share exact for the forms the derivatives bring (a lone squared denominator)."""
from __future__ import annotations

import ctypes
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from shearer_codegen import codegen, codegen_jacobian, equations
from shearer_core import ShearerParams, _jacobian, compiled, dostep, jacobian
from shearer_core.integrator import N_PORT
from system_tools import c_compiler
from compare import assert_same_bits

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "core"))
from test_jacobian import cases  # noqa: E402 - the same random admissible cases


def test_the_committed_jacobian_files_match_their_sources():
    for path in (codegen_jacobian.JACOBIAN_PY, codegen_jacobian.JACOBIAN_C, codegen_jacobian.JACOBIAN_H):
        assert codegen_jacobian.committed_hash(path) == codegen_jacobian.source_hash(), \
            f"{path} is stale: run python -m shearer_codegen.codegen"


def test_regenerating_the_jacobian_reproduces_the_committed_text():
    for path, text in codegen_jacobian.generate_all().items():
        assert text == path.read_text(), f"{path} differs from what the generator makes: make regen"


def test_the_kernel_printer_divides_by_a_whole_product_printed_power():
    """sympy prints a/b**2 as a/ + b**2; printed as b*b that was a/b*b = a (b divided once)."""
    a, b, c = sp.symbols("a b c", positive=True)
    values = {a: 1.3, b: 0.7, c: 2.1}
    printer = equations.KernelPrinter()
    for expr in (a / b ** 2, -3 * a * c / b ** 3, a * b / (a + b) ** 2, a / b ** sp.Rational(3, 2),
                 a / (b ** 2 * c), 1 / b ** 2, a ** 2 / b, a * b ** 2):
        text = printer.doprint(expr)
        got = eval(text, {"sqrt": math.sqrt}, {str(k): v for k, v in values.items()})
        assert got == pytest.approx(float(expr.subs(values)), rel=1e-15), (expr, text)


@pytest.fixture(scope="module")
def c_jacobian(tmp_path_factory):
    cc = c_compiler("the C Jacobian is not tested")
    directory = tmp_path_factory.mktemp("jacobian")
    library = compiled.compile_shared(codegen_jacobian.JACOBIAN_C, directory / "jacobian.so", cc,
                                      include=[codegen_jacobian.JACOBIAN_C.parent])
    lib = ctypes.CDLL(str(library))
    ptr = ctypes.POINTER(ctypes.c_double)
    for name in ("shearer_derivatives", "shearer_state_jacobian", "shearer_output_jacobian"):
        getattr(lib, name).restype = None
    return lib, ptr


def _doubles(values):
    values = [float(v) for v in values]
    return (ctypes.c_double * len(values))(*values)


def test_the_c_jacobian_equals_the_python_one_bit_for_bit(c_jacobian):
    lib, _ = c_jacobian
    n_out, n_in = dostep.N_OUTPUTS, dostep.N_INPUTS
    for name, params, external, x, inputs, ref in cases(seed=4):
        p = params.as_tuple()
        ref_py = None if ref is None else [float(v) for v in ref]
        ref_c = None if ref is None else _doubles(ref)
        py = [[0.0] * 10, [0.0] * 100, [0.0] * 10 * n_in, [0.0] * n_out * 10, [0.0] * n_out * n_in]
        jacobian.state_jacobian(list(x), list(inputs), p, external, ref_py, *py[:3])
        jacobian.output_jacobian(list(x), list(inputs), p, external, ref_py, *py[3:])
        c = [(ctypes.c_double * len(buffer))() for buffer in py]
        args = (_doubles(x), _doubles(inputs), _doubles(p), ctypes.c_int(int(external)), ref_c)
        lib.shearer_state_jacobian(*args, *c[:3])
        lib.shearer_output_jacobian(*args, *c[3:])
        for what, a, b in zip(("dx", "dfdx", "dfdu", "dydx", "dydu"), py, c):
            assert_same_bits(np.array(a), np.array(b[:]), f"{name}: {what}")
        alone = [0.0] * 10, (ctypes.c_double * 10)()
        jacobian.derivatives(list(x), list(inputs), p, external, ref_py, alone[0])
        lib.shearer_derivatives(*args, alone[1])
        assert_same_bits(np.array(alone[0]), np.array(alone[1][:]), f"{name}: derivatives")
        assert_same_bits(np.array(alone[0]), np.array(py[0]), f"{name}: derivatives vs dx")


def test_the_c_exports_only_the_functions_of_its_header():
    source = codegen_jacobian.JACOBIAN_C.read_text()
    exported = [line.split("(")[0] for line in source.splitlines()
                if line[:1].isalpha() and "(" in line and not line.startswith(("static", "#"))]
    assert exported == ["void shearer_derivatives", "void shearer_state_jacobian", "void shearer_output_jacobian"]
    header = codegen_jacobian.JACOBIAN_H.read_text()
    assert all(name.split()[1] + "(" in header for name in exported)


def test_the_generated_functions_compile_with_numba_and_give_the_python_bits():
    numba = pytest.importorskip("numba")
    from shearer_core import backend
    own_libm = backend.get("numba").libm   # the kernel's own sin/cos, compiled as the kernel binds them
    params = ShearerParams.guided()
    p = np.array(params.as_tuple())
    for name, _, external, x, inputs, ref in cases(seed=5):
        port = np.zeros(N_PORT)
        port[:6] = inputs[4:10] if external else 0.0
        port[10:] = inputs[10:]   # the arm torques
        if ref is not None:
            port[6:10] = ref
        x, f = x.copy(), inputs[:4].copy()
        for function, args, sizes in (
                (_jacobian.accelerations_jacobian_into, (x, f, port, p), (5, 5 * len(_jacobian.COLUMNS))),
                (_jacobian.observables_jacobian_into, (x, p), (240,)),
                (_jacobian.port_forces_jacobian_into, (x, port, p), (2 * (10 + N_PORT),))):
            compiled_function = backend._rebound(numba.njit(cache=False), function, **own_libm)
            python = [[0.0] * n for n in sizes]
            function(*(a.tolist() for a in args), *python)
            jit = [np.zeros(n) for n in sizes]
            compiled_function(*args, *jit)
            for a, b in zip(python, jit):
                assert a == b.tolist(), (name, function.__name__)
        break   # one case: numba compiles each function once per signature (seconds each)
