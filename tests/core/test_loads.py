"""Drum load sources: the paper's Eq. 8, and recorded traces with precise error messages."""
from __future__ import annotations

import math

import numpy as np
import pytest
from compare import same_bits

from shearer_core import HarmonicLoads, TraceLoads
from shearer_core.loads import write_trace_csv

HEADER = "time,f1,f2,f3,f4"


def eq8(t, F0, F, omega, beta):
    """Eq. 8 written out per load: f_i(t) = F_i0 + F_i sin(omega_i t + beta_i)."""
    return [F0[i] + F[i] * math.sin(omega[i] * t + beta[i]) for i in range(4)]


@pytest.mark.parametrize("t", [0.0, 0.1, 0.2618, 1.0, 7.3, 29.999])
def test_harmonic_loads_follow_eq8(t):
    paper = HarmonicLoads()
    beta = (0.0, math.radians(90), 0.0, math.radians(90))
    assert paper(t) == pytest.approx(eq8(t, (800,) * 4, (500,) * 4, (6,) * 4, beta), rel=1e-14)
    custom = HarmonicLoads(F0=(1, -2, 3, 0), F=(10, 20, 0, 40), omega=(1, 2, 3, 4), beta=(0, 1, 2, 3))
    assert custom(t) == pytest.approx(eq8(t, (1, -2, 3, 0), (10, 20, 0, 40), (1, 2, 3, 4),
                                          (0, 1, 2, 3)), rel=1e-14, abs=1e-12)


def test_harmonic_loads_evaluate_arrays_of_times():
    loads = HarmonicLoads()
    times = np.linspace(0.0, 3.0, 7)
    table = loads(times)
    assert table.shape == (7, 4)
    assert np.asarray(loads(1.5)).shape == (4,)
    for row, t in zip(table, times):
        assert row == pytest.approx(loads(float(t)), rel=1e-15)


def eq8_outer(t, loads):
    """Eq. 8 over the outer product of times and coefficients, as HarmonicLoads evaluated it
    before it shared the sin of equal loads: the bits simulate's loads had then."""
    F0, F, omega, beta = (np.array(getattr(loads, n)) for n in ("F0", "F", "omega", "beta"))
    return F0 + F * np.sin(np.multiply.outer(np.asarray(t, dtype=float), omega) + beta)


@pytest.mark.parametrize("loads", [
    HarmonicLoads(),                                                    # f1 = f3, f2 = f4: two sin columns
    HarmonicLoads(F0=(1, 2, 3, 4.5), F=(3, 4, 5, 6), omega=(1.1, 2.3, 6, 7e3), beta=(0.3, 1, 2, -3)),
    HarmonicLoads(F0=(-0.0, 0.0, 0.0, 0.0), F=(-0.0, -0.0, 1e300, 1e300), omega=(0.0,) * 4, beta=(0.0,) * 4),
], ids=["paper", "distinct", "signed-zeros"])
def test_harmonic_loads_have_the_bits_of_eq8_over_the_outer_product(loads):
    times = np.arange(2 * 300_000 + 1) * (1e-4 / 2)    # simulate's stage times, 30 s at 1e-4 s
    for t in (times, times[:7], times[:0], times[:6].reshape(2, 3), 0.3, [0.1, 0.2]):
        got, expected = loads(t), eq8_outer(t, loads)
        assert got.shape == expected.shape and same_bits(got, expected)


@pytest.mark.parametrize("changes, word", [
    ({"F0": (1, 2, 3)}, "F0"), ({"F": (1, 2, 3, 4, 5)}, "F"),
    ({"omega": (6, math.nan, 6, 6)}, "omega"), ({"beta": (0, 0, math.inf, 0)}, "beta"),
])
def test_harmonic_loads_reject_bad_coefficients(changes, word):
    with pytest.raises(ValueError, match=word):
        HarmonicLoads(**changes)


def write(tmp_path, *lines, name="trace.csv"):
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


def test_trace_interpolates_linearly_between_samples(tmp_path):
    path = write(tmp_path, HEADER, "0,0,10,-4,1", "1,2,30,-4,1", "3,6,30,0,1")
    trace = TraceLoads.from_csv(path)
    assert trace(0.5) == pytest.approx([1.0, 20.0, -4.0, 1.0])
    assert trace(2.0) == pytest.approx([4.0, 30.0, -2.0, 1.0])
    assert trace(np.array([0.0, 3.0])) == pytest.approx(np.array([[0, 10, -4, 1], [6, 30, 0, 1]]))


def test_trace_round_trips_through_fmpy_csv_format(tmp_path):
    time = np.linspace(0.0, 2.0, 9)
    loads = HarmonicLoads()(time)
    write_trace_csv(tmp_path / "fmpy.csv", time, loads)
    assert (tmp_path / "fmpy.csv").read_text().splitlines()[0] == "time,f1,f2,f3,f4"
    trace = TraceLoads.from_csv(tmp_path / "fmpy.csv")
    assert np.array_equal(trace.time, time) and np.array_equal(trace.loads, loads)   # full precision


def test_trace_columns_are_found_by_name(tmp_path):
    path = write(tmp_path, "f4, f3,extra,time,f2,f1", "4,3,99,0,2,1", "8,6,99,1,4,2")
    assert TraceLoads.from_csv(path)(1.0) == pytest.approx([2, 4, 6, 8])


# Refusals of trace files (line, column, expectation): tests/test_trace_csv.py.
@pytest.mark.parametrize("time, loads, words", [
    ([0, 1, 1], [[1] * 4] * 3, ("row 3", "column time", "repeats 1.0 s (row 2)", "strictly increasing")),
    ([0, 2, 1], [[1] * 4] * 3, ("row 3", "goes back from 2.0 s (row 2)")),
    ([0, math.nan, 2], [[1] * 4] * 3, ("row 2", "column time", "nan", "not finite")),
    ([0, 1, 2], [[1] * 4, [1, 1, math.nan, 1], [1] * 4], ("row 2", "column f3", "f3 = nan")),
    ([0, 1], [[1] * 4, [1, 1, 1, math.inf]], ("row 2", "column f4", "inf")),
    ([0], [[1] * 4], ("two samples",)),
    ([0, 1], [[1] * 3] * 2, ("shape (2, 4)",)),
])
def test_bad_trace_arrays_are_refused_naming_row_and_column(time, loads, words):
    with pytest.raises(ValueError) as refused:
        TraceLoads(time, loads, source="my trace")
    message = str(refused.value)
    assert message.startswith("my trace")
    for word in words:
        assert word in message, message


def test_trace_refuses_times_outside_its_range_unless_holding(tmp_path):
    path = write(tmp_path, HEADER, "0.5,1,2,3,4", "1.5,5,6,7,8")
    strict = TraceLoads.from_csv(path)
    with pytest.raises(ValueError, match=r"t = 2\.0 s .*\[0\.5, 1\.5\].*hold=True"):
        strict(2.0)
    with pytest.raises(ValueError, match=r"t = 0\.0 s"):
        strict(np.array([0.0, 1.0]))
    held = TraceLoads.from_csv(path, hold=True)
    assert held(np.array([0.0, 1.0, 9.0])) == pytest.approx(
        np.array([[1, 2, 3, 4], [3, 4, 5, 6], [5, 6, 7, 8]]))


# -- time derivatives (fmi2GetRealOutputDerivatives of CuttingLoad) -----------------------------

def _central(f, t, h, order):
    """Central finite difference of f over time, orders 1 and 2."""
    if order == 1:
        return (np.asarray(f(t + h)) - np.asarray(f(t - h))) / (2 * h)
    return (np.asarray(f(t + h)) - 2 * np.asarray(f(t)) + np.asarray(f(t - h))) / h ** 2


@pytest.mark.parametrize("order, h, rel", [(1, 1e-4, 1e-7), (2, 1e-3, 1e-5)])
def test_harmonic_derivatives_are_those_of_eq8(order, h, rel):
    """Exact derivatives against central differences of the loads themselves; the
    tolerances are the differences' own truncation ((omega h)^2 / 6 and / 12, and round-off)."""
    custom = HarmonicLoads(F0=(1, -2, 3, 0), F=(10, 20, 0, 40), omega=(1, 2, 3, 4), beta=(0, 1, 2, 3))
    for loads in (HarmonicLoads(), custom):
        peak = np.max(np.abs(np.asarray(loads.F) * np.asarray(loads.omega) ** order))
        for t in (0.0, 0.2618, 1.0, 7.3):
            exact = loads.derivative(t, order)
            assert np.max(np.abs(exact - _central(loads, t, h, order))) <= rel * peak


def test_harmonic_derivatives_are_the_closed_forms():
    loads, t = HarmonicLoads(), np.array([0.0, 0.5, 3.1])
    phase = np.multiply.outer(t, (6.0,) * 4) + np.array(loads.beta)
    assert np.allclose(loads.derivative(t, 1), 500 * 6 * np.cos(phase), rtol=1e-15, atol=1e-12)
    assert np.allclose(loads.derivative(t, 2), -500 * 36 * np.sin(phase), rtol=1e-15, atol=1e-11)
    assert np.allclose(loads.derivative(t, 3), -500 * 216 * np.cos(phase), rtol=1e-15, atol=1e-10)
    assert np.array_equal(loads.derivative(t, 0), loads(t))
    assert loads.derivative(t, 1).shape == (3, 4) and loads.derivative(0.5, 2).shape == (4,)


@pytest.mark.parametrize("order", [-1, 1.5, True, "1"])
def test_a_derivative_order_that_is_not_a_whole_number_is_refused(order):
    for loads in (HarmonicLoads(), TraceLoads([0.0, 1.0], np.zeros((2, 4)))):
        with pytest.raises(ValueError, match="derivative order"):
            loads.derivative(0.5, order)


TRACE_T = np.array([0.0, 0.001, 0.003, 0.0035, 0.006])
TRACE_F = np.array([[0.0, 5.0, -1.0, 2.0], [1.0, 4.0, 0.0, 2.0], [3.0, 0.0, 2.5, 2.0],
                    [2.0, 1.0, 2.0, 7.0], [0.0, 0.0, 0.0, 0.0]])


def test_trace_derivative_is_the_slope_of_the_segment_ahead():
    trace = TraceLoads(TRACE_T, TRACE_F, hold=True)
    slopes = np.diff(TRACE_F, axis=0) / np.diff(TRACE_T)[:, None]
    for i in range(len(TRACE_T) - 1):
        a, b = TRACE_T[i], TRACE_T[i + 1]
        for t in (a, a + 0.3 * (b - a), b - 1e-7):        # a knot takes the segment starting there
            assert np.allclose(trace.derivative(t), slopes[i], rtol=1e-12, atol=1e-9)
            h = 0.2 * (b - t)                              # a one-sided difference inside the segment
            assert np.allclose(trace.derivative(t), (trace(t + h) - trace(t)) / h, rtol=1e-8, atol=1e-6)
        assert np.array_equal(trace.derivative(a, 2), np.zeros(4))


def test_trace_derivative_on_a_knot_that_a_communication_point_rounds_past():
    """3 * 0.001 is 0.0030000000000000005 > 0.003: still on the knot, the segment ahead."""
    trace = TraceLoads(TRACE_T, TRACE_F, hold=True)
    ahead = (TRACE_F[3] - TRACE_F[2]) / (TRACE_T[3] - TRACE_T[2])
    for t in (3 * 0.001, np.nextafter(0.003, 0.0)):
        assert np.allclose(trace.derivative(t), ahead, rtol=1e-12)


def test_extrapolating_from_a_knot_with_the_slope_gives_the_interpolant():
    """The held-then-extrapolated input f(t_k) + f'(t_k) tau is the interpolant over a step
    between knots: what `shearer run --fmu` hands the FMU with a table."""
    trace = TraceLoads(TRACE_T, TRACE_F, hold=True)
    for a, b in zip(TRACE_T[:-1], TRACE_T[1:]):
        tau = np.linspace(0.0, b - a, 5)
        assert np.allclose(trace(a) + np.multiply.outer(tau, trace.derivative(a)), trace(a + tau),
                           rtol=1e-13, atol=1e-12)


def test_trace_derivative_at_the_ends():
    held = TraceLoads(TRACE_T, TRACE_F, hold=True)
    for t in (-1.0, 0.006, 0.006 * (1 - 1e-12), 9.0):       # the held ends are flat
        assert np.array_equal(held.derivative(t), np.zeros(4))
    ended = TraceLoads(TRACE_T, TRACE_F)                     # the last sample ends the last segment
    assert np.allclose(ended.derivative(0.006), (TRACE_F[-1] - TRACE_F[-2]) / 0.0025, rtol=1e-12)
    with pytest.raises(ValueError, match="outside the recorded range"):
        ended.derivative(0.0061)
    times = np.array([0.0, 0.0005, 0.0031, 0.01])
    assert held.derivative(times).shape == (4, 4)
    assert np.allclose(held.derivative(times)[1], held.derivative(0.0005))


def test_a_time_an_ulp_past_the_last_sample_is_its_end_as_a_dosteps_time_is():
    """0.1 + 0.1 + 0.1 = 0.30000000000000004: a run of three 0.1 s steps over a 0.3 s trace
    ends on its last sample (dostep.time_matches), 1e-6 s past it is outside."""
    time = [0.0, 0.1, 0.2, 0.3]
    trace = TraceLoads(time, np.arange(16.0).reshape(4, 4))
    end = 0.1 + 0.1 + 0.1
    assert end > 0.3 and trace.covers(end) and trace.covers(-1e-17)
    assert np.array_equal(trace(end), trace.loads[-1])
    assert not trace.covers(0.3 + 1e-6) and not trace.covers(-1e-6)
    for outside in (0.3 + 1e-6, -1e-6):
        with pytest.raises(ValueError, match="outside the recorded range"):
            trace(outside)
