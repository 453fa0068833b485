"""The kernel's own sin and cos (shearer_codegen/libm_source.py, printed into _kernel.py and
_dostep.c): fdlibm's constants, accurate against a correctly rounded reference (mpmath) and
within an ulp of the platform's libm over millions of points, the same bits in Python, numba
and C, NaN for NaN and +-Inf without an FP exception, and no platform sin/cos left."""
from __future__ import annotations

import ctypes
import importlib.util
import math
import re
import struct

import numpy as np
import pytest

from shearer_codegen import libm, libm_source
from shearer_core import _kernel, backend, compiled
from system_tools import c_compiler

needs_numba = pytest.mark.skipif(importlib.util.find_spec("numba") is None, reason="numba is not installed")
SPECIALS = (0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, -1e-310, 7.450580596923828e-09,
            math.nan, -math.nan, math.inf, -math.inf, 1.7976931348623157e308, -1.7976931348623157e308,
            0.7853981633974483, 0.7853984832763672, 1647100.0, math.nextafter(1647100.0, 0.0),
            6381956970095103 * 2.0 ** 797)     # the double nearest a multiple of pi/2 (Muller)

# libm_source.py translated whole (_dostep.c holds the functions its kernel calls of it: sincos)
_HARNESS = r"""
void test_sincos(const double *x, double *s, double *c, long n)
{
    for (long i = 0; i < n; i++) shearer_sincos(x[i], s + i, c + i);
}
void test_libm(int which, const double *x, double *y, long n)
{
    for (long i = 0; i < n; i++) y[i] = which ? shearer_cos(x[i]) : shearer_sin(x[i]);
}
void test_platform(int which, const double *x, double *y, long n)
{
    for (long i = 0; i < n; i++) y[i] = which ? cos(x[i]) : sin(x[i]);
}
/* the exceptions a trapping host traps, raised while computing y (0: none) */
int test_exceptions(int which, const double *x, volatile double *y, long n)
{
    feclearexcept(FE_ALL_EXCEPT);
    for (long i = 0; i < n; i++) y[i] = which ? shearer_cos(x[i]) : shearer_sin(x[i]);
    return fetestexcept(FE_INVALID | FE_DIVBYZERO | FE_OVERFLOW);
}
"""


@pytest.fixture(scope="module")
def c_libm(tmp_path_factory):
    """_dostep.c's shearer_sin/shearer_cos, and the platform's sin/cos, over arrays."""
    cc = c_compiler("the C sin/cos are not tested")
    directory = tmp_path_factory.mktemp("libm")
    (directory / "harness.c").write_text("\n".join(["#include <fenv.h>", "#include <math.h>", *libm.c_lines(), _HARNESS]))
    lib = ctypes.CDLL(str(compiled.compile_shared(directory / "harness.c", directory / "harness.so", cc)))
    pointer = ctypes.POINTER(ctypes.c_double)
    for name in ("test_libm", "test_platform", "test_exceptions"):
        getattr(lib, name).argtypes = [ctypes.c_int, pointer, pointer, ctypes.c_long]
    lib.test_sincos.argtypes = [pointer, pointer, pointer, ctypes.c_long]

    def call(name, which, x):
        x = np.ascontiguousarray(x, dtype=float)
        y = np.empty_like(x)
        if name == "test_sincos":
            lib.test_sincos(x.ctypes.data_as(pointer), y.ctypes.data_as(pointer), (c := np.empty_like(x)).ctypes.data_as(pointer), x.size)
            return y, c
        status = getattr(lib, name)(which, x.ctypes.data_as(pointer), y.ctypes.data_as(pointer), x.size)
        return (y, status) if name == "test_exceptions" else y
    return call


def _bits(values):
    return np.asarray(values, dtype=float).view(np.int64)


def _ulp_distance(a, b):
    """|a - b| in ulps (doubles of the same sign: the difference of their ordered bit patterns)."""
    def ordered(v):
        bits = _bits(v)
        return np.where(bits < 0, np.int64(-0x8000000000000000) - bits, bits)
    return np.abs(ordered(a) - ordered(b))


def points(n, seed=0):
    """n arguments: 70 % over the model's angles (|x| < 2, past the rocker limit pi/2), 20 % medium
    (pi/4 .. 2^20 pi/2, log-uniform), 10 % large (up to 1e300), random signs."""
    rng = np.random.default_rng(seed)
    model, medium = int(0.7 * n), int(0.2 * n)
    large = n - model - medium
    x = np.concatenate([rng.uniform(-2.0, 2.0, model),
                        np.exp(rng.uniform(math.log(0.78), math.log(1647100.0), medium)),
                        np.exp(rng.uniform(math.log(1647100.0), math.log(1e300), large))])
    return x * np.where(rng.random(n) < 0.5, -1.0, 1.0)


def test_the_constants_are_fdlibms_bits():
    """Each coefficient's value is the one of the hex words fdlibm gives beside it."""
    text = libm.SOURCE.read_text()
    pairs = re.findall(r"^(LIBM_\w+) = \S+\s+# 0x([0-9A-F]{8}), 0x([0-9A-F]{8})", text, re.M)
    pieces = re.findall(r"^    \S+,\s+# 0x([0-9A-F]{8}), 0x([0-9A-F]{8})", text.split("LIBM_PIO2_PIECES")[1], re.M)
    assert len(pairs) == 17 and len(pieces) == 8
    for name, high, low in pairs:
        assert struct.pack(">d", getattr(libm_source, name)).hex() == (high + low).lower(), name
    for value, (high, low) in zip(libm_source.LIBM_PIO2_PIECES, pieces):
        assert struct.pack(">d", value).hex() == (high + low).lower()
    assert len(libm_source.LIBM_IPIO2) == 66 and max(libm_source.LIBM_IPIO2) < 2 ** 24


def test_the_python_kernel_runs_the_printed_source():
    for name in _kernel.LIBM_FUNCTIONS:
        assert getattr(_kernel, name).__code__.co_code == getattr(libm_source, name).__code__.co_code, name


def test_no_platform_transcendental_is_left_in_the_kernels():
    """Only sqrt (correctly rounded by IEEE 754) and fabs remain of the platform's libm."""
    c = re.sub(r"/\*.*?\*/", "", compiled.SOURCE.read_text(), flags=re.S)
    called = set(re.findall(r"\b([a-z_][a-z0-9_]*)\s*\(", c))
    libm_calls = {"sin", "cos", "tan", "asin", "acos", "atan", "atan2", "exp", "log", "pow", "fma", "floor",
                  "sinh", "cosh", "tanh", "expm1", "log1p", "hypot", "cbrt"}
    assert not called & libm_calls, called & libm_calls
    python = _kernel.__loader__.get_source(_kernel.__name__)
    assert re.findall(r"^(?:from|import) .*$", python, re.M) == ["from math import sqrt"]
    assert "shearer_sincos(" in c and "shearer_sincos(" in python


def test_the_translator_refuses_what_it_cannot_translate_faithfully(tmp_path, monkeypatch):
    cases = {"a platform sin": "def f(x: float) -> float:\n    return sin(x)\n",
             "an int division": "def f(n: int) -> float:\n    return n / 2\n",
             "an undeclared local": "def f(x: float) -> float:\n    y = x\n    return y\n",
             "a long literal": "def f(x: float) -> float:\n    return 0.1 * x\n"}
    for what, source in cases.items():
        path = tmp_path / f"{len(what)}.py"
        path.write_text(source)
        monkeypatch.setattr(libm, "SOURCE", path)
        with pytest.raises(ValueError):
            libm.c_lines()
            pytest.fail(what)


def _correctly_rounded_error(function, reference, xs):
    """Largest |ours - exact| in ulps of the exact value (mpmath at 160 bits; it widens its
    working precision by the argument's exponent, so large arguments are reduced exactly)."""
    import mpmath
    with mpmath.workprec(160):
        worst = 0.0
        for x in xs:
            exact = reference(mpmath.mpf(float(x)))
            worst = max(worst, float(abs(mpmath.mpf(function(float(x))) - exact) / math.ulp(float(exact))))
    return worst


def test_the_error_is_below_0_75_ulp_against_a_correctly_rounded_reference():
    """Measured on this sample: 0.709 ulp (sin), 0.698 (cos); on 4x as many points 0.748 / 0.741
    (fdlibm's own bound is < 1 ulp)."""
    import mpmath
    xs = np.concatenate([points(5000, seed=5), [x for x in SPECIALS if math.isfinite(x)]])
    sin_error = _correctly_rounded_error(_kernel.shearer_sin, mpmath.sin, xs)
    cos_error = _correctly_rounded_error(_kernel.shearer_cos, mpmath.cos, xs)
    print(f"max error against mpmath over {xs.size} points: sin {sin_error:.3f} ulp, cos {cos_error:.3f} ulp")
    assert sin_error < 0.75 and cos_error < 0.75


# FreeBSD msun's tests/trig_test.c (David Schultz, 2008), run_reduction_tests: doubles very
# close to odd multiples of pi, where sin is tiny and every bit of the reduction counts
FREEBSD_PI_ODD = (3.1415926535897931, 91.106186954104004, 642615.9188844458, 3397346.5699258847,
                  6134899525417045.0, 3.0213551960457761e+43, 1.2646209897993783e+295, 6.2083625380677099e+307)


def hard_arguments():
    """The arguments where a reduction loses its last bits: the doubles nearest k pi/2 and two
    neighbours on each side (k = 1 .. 259, then log-spaced to 1e18: Cody-Waite up to 2^20 pi/2,
    Payne-Hanek beyond), FreeBSD's near-odd multiples of pi, Muller's worst case, powers of 2
    and 10 up to DBL_MAX; both signs."""
    import mpmath
    ks = list(range(1, 260)) + sorted({int(k) for k in np.round(np.logspace(2.5, 18, 300))})
    xs = []
    with mpmath.workprec(300):
        for k in ks:
            x = float(mpmath.mpf(k) * mpmath.pi / 2)
            below, above = math.nextafter(x, 0.0), math.nextafter(x, math.inf)
            xs += [math.nextafter(below, 0.0), below, x, above, math.nextafter(above, math.inf)]
    xs += [*FREEBSD_PI_ODD, SPECIALS[-1], 1e22, 1e300, 1.7976931348623157e308,
           *(2.0 ** e for e in range(20, 1024, 7)), *(10.0 ** e for e in range(7, 309, 3))]
    return np.array(xs + [-x for x in xs])


def test_hard_arguments_are_within_0_75_ulp_in_python_and_c(c_libm):
    """The reduction's hard cases against mpmath at 400 bits (the exact value near a multiple
    of pi/2 is ~1e-17 of an argument up to 1e18). Measured: 0.612 ulp (sin), 0.602 (cos);
    without fdlibm's pio2_3t term the reduction is ~25 000 ulp off there. The C gives the
    Python's bits, and so the same errors."""
    import mpmath
    xs = hard_arguments()
    for which, name, reference in ((0, "shearer_sin", mpmath.sin), (1, "shearer_cos", mpmath.cos)):
        python = np.array([getattr(_kernel, name)(x) for x in xs])
        c = c_libm("test_libm", which, xs)
        with mpmath.workprec(400):
            exact = [reference(mpmath.mpf(x)) for x in xs]
            errors = [float(abs(mpmath.mpf(y) - e) / math.ulp(float(e))) for y, e in zip(c, exact)]
        worst = int(np.argmax(errors))
        print(f"{name}: {xs.size} hard arguments, max {errors[worst]:.3f} ulp at {xs[worst]!r}")
        assert errors[worst] < 0.75, xs[worst]
        assert python.tobytes() == c.tobytes(), xs[np.flatnonzero(_bits(python) != _bits(c))[:5]]


def test_within_an_ulp_of_the_platform_libm_over_millions_of_points(c_libm):
    """Two results each within 1 ulp of the truth differ by at most 1 ulp. Measured against
    glibc 2.36 (x86-64): 2.84 % of sin and of cos values differ, by one ulp."""
    x = points(2_000_000, seed=1)
    for which, name in ((0, "sin"), (1, "cos")):
        ours, platform = c_libm("test_libm", which, x), c_libm("test_platform", which, x)
        distance = _ulp_distance(ours, platform)
        print(f"{name}: {np.mean(distance > 0):.2%} of {x.size} differ from the platform's, max {distance.max()} ulp")
        assert distance.max() <= 1, x[np.argmax(distance)]


@needs_numba
def test_python_numba_and_c_give_the_same_bits(c_libm):
    """C and numba on 2 million points, Python on 100 000 of them (it is ~3 us per call)."""
    import numba

    def loop(x, out):
        for i in range(x.size):
            out[i] = libm_function(x[i])

    compiled_libm = backend.get("numba").libm
    x = np.concatenate([points(2_000_000, seed=2), SPECIALS])
    python_x = np.concatenate([x[::20], SPECIALS])
    for which, name in ((0, "shearer_sin"), (1, "shearer_cos")):
        c = c_libm("test_libm", which, x)
        jitted = backend._rebound(numba.njit, loop, libm_function=compiled_libm[name])
        numba_out = np.empty_like(x)
        jitted(x, numba_out)
        python = np.array([getattr(_kernel, name)(v) for v in python_x])
        assert np.array_equal(_bits(numba_out), _bits(c)), name
        assert np.array_equal(_bits(python), _bits(c_libm("test_libm", which, python_x))), name


def test_special_values(c_libm):
    """+-0 and subnormals keep their sign and value in sin (cos 1), NaN and +-Inf give NaN, and
    no call raises FE_INVALID, FE_DIVBYZERO or FE_OVERFLOW (what a trapping host traps)."""
    x = np.array(SPECIALS)
    for which, function in ((0, _kernel.shearer_sin), (1, _kernel.shearer_cos)):
        c, raised = c_libm("test_exceptions", which, x)
        assert raised == 0, f"{'cos' if which else 'sin'} raised FP exceptions {raised:#x}"
        python = np.array([function(v) for v in SPECIALS])
        assert np.array_equal(np.isnan(python), ~np.isfinite(x))
        assert np.all(np.abs(python[np.isfinite(x)]) <= 1.0)
    tiny = [0.0, -0.0, 5e-324, -5e-324, -1e-310, 2.2250738585072014e-308]
    assert _bits([_kernel.shearer_sin(v) for v in tiny]).tolist() == _bits(tiny).tolist()
    assert [_kernel.shearer_cos(v) for v in tiny] == [1.0] * len(tiny)


def _sincos_arguments():
    """Every kind of argument: the model's angles, medium and large ones, the reduction's hard cases
    (near multiples of pi/2, up to DBL_MAX, both signs), +-0, subnormals, tiny, NaN, +-Inf."""
    return np.concatenate([points(1_000_000, seed=3), hard_arguments(), SPECIALS,
                           [-x for x in SPECIALS], [math.nextafter(0.7853984832763672, 0.0), -7.45e-09]])


def test_sincos_gives_sin_and_cos_bits_from_one_reduction_in_c(c_libm):
    x = _sincos_arguments()
    s, c = c_libm("test_sincos", 0, x)
    assert s.tobytes() == c_libm("test_libm", 0, x).tobytes(), x[_bits(s) != _bits(c_libm("test_libm", 0, x))][:5]
    assert c.tobytes() == c_libm("test_libm", 1, x).tobytes(), x[_bits(c) != _bits(c_libm("test_libm", 1, x))][:5]


def test_sincos_gives_sin_and_cos_bits_in_python_and_numba(c_libm):
    """Python on every 20th of the arguments (it is ~3 us a call), numba on all of them; each against
    the C's separate sin and cos."""
    x = _sincos_arguments()
    python_x = np.concatenate([x[::20], hard_arguments(), SPECIALS])
    pairs = np.array([_kernel.shearer_sincos(float(v)) for v in python_x])
    assert pairs[:, 0].tobytes() == c_libm("test_libm", 0, python_x).tobytes()
    assert pairs[:, 1].tobytes() == c_libm("test_libm", 1, python_x).tobytes()
    assert pairs[:, 0].tobytes() == np.array([_kernel.shearer_sin(float(v)) for v in python_x]).tobytes()
    if importlib.util.find_spec("numba") is None:
        pytest.skip("numba is not installed")
    import numba

    def loop(x, s, c):
        for i in range(x.size):
            s[i], c[i] = sincos(x[i])

    jitted = backend._rebound(numba.njit, loop, sincos=backend.get("numba").libm["shearer_sincos"])
    s, c = np.empty_like(x), np.empty_like(x)
    jitted(x, s, c)
    assert s.tobytes() == c_libm("test_libm", 0, x).tobytes()
    assert c.tobytes() == c_libm("test_libm", 1, x).tobytes()


def test_the_kernels_reduce_each_angle_once():
    """Where a kernel function takes the sin and the cos of one angle it calls sincos, once per angle
    (equations.share_sincos), in the Python and in the C: no function left with both calls of one
    argument, and none reducing an angle twice."""
    from shearer_core import _jacobian

    texts = {"_kernel.py": _kernel.__loader__.get_source(_kernel.__name__),
             "_jacobian.py": _jacobian.__loader__.get_source(_jacobian.__name__),
             "_dostep.c": compiled.SOURCE.read_text(), "_jacobian.c": (compiled.SOURCE.parent / "_jacobian.c").read_text()}
    for where, text in texts.items():
        functions = re.split(r"\n(?=def |static |void )", text)
        reduced = 0
        for function in functions:
            if re.match(r"(def|static \w+) (libm_|shearer_)", function):
                continue       # the libm itself
            sines = set(re.findall(r"\bshearer_sin\((\w+)\)", function))
            cosines = set(re.findall(r"\bshearer_cos\((\w+)\)", function))
            assert not sines & cosines, (where, sines & cosines)
            angles = re.findall(r"\bshearer_sincos\((\w+)", function)
            assert len(angles) == len(set(angles)), (where, angles)
            reduced += len(angles)
        assert reduced >= 5, where


def test_share_sincos_names_the_pair_after_the_cse_lines_and_keeps_every_other_text():
    from shearer_codegen.equations import share_sincos

    lines = ["    a = shearer_sin(x)", "    b = a*shearer_cos(x) + c", "    d = shearer_cos(x)",
             "    e = shearer_sin(y)", "    f = shearer_sin(x)", "    g = shearer_cos(z)*shearer_sin(z)"]
    assert share_sincos(lines) == [
        "    a, d = shearer_sincos(x)", "    b = a*d + c", "    e = shearer_sin(y)", "    f = a",
        "    sin_z, cos_z = shearer_sincos(z)", "    g = cos_z*sin_z"]
