"""The C build of the kernel (shearer_codegen.codegen_c) computes what the Python kernel does:
accelerations and observables at random states, and a whole RK4 run against simulate()."""
from __future__ import annotations


import numpy as np
import pytest

from compare import peak_relative_error
from shearer_core import HarmonicLoads, ShearerParams, simulate
from shearer_codegen import codegen_c, equations
from kernel_lines import read_assignments
from shearer_core import _kernel
from shearer_core.model import OBSERVABLES, state_problem
from shearer_core.integrator import N_PORT
from shearer_core.simulation import sample_loads, stage_times
import fmu_tools


@pytest.fixture(scope="module")
def c_kernel():
    return fmu_tools.c_kernel()


def random_states(count, seed=6):
    """Physically meaningful states (state_problem is None) spread over the model's range."""
    rng, params, states = np.random.default_rng(seed), ShearerParams(), []
    while len(states) < count:
        q = rng.normal(0.0, [0.02, 0.02, 0.05, 0.2, 0.2])
        qd = rng.normal(0.0, [0.5, 0.5, 0.5, 2.0, 2.0])
        if state_problem(q, qd, params) is None:
            port = np.concatenate([rng.normal(0.0, 1e4, 2), rng.normal(0.0, [2e6, 1e3, 2e6, 1e3]),
                                   rng.normal(0.0, [0.01, 0.1, 0.01, 0.1]),
                                   rng.normal(0.0, 1e4, 2)])   # F, K/C, s_k/s_dot_k, tau_arm
            states.append((q, qd, rng.normal(800.0, 500.0, 4), port))
    return states


def test_c_accelerations_equal_the_python_kernel_at_random_states(c_kernel):
    p = ShearerParams().replace(k3=2.3e6, c4=870.0, alpha2=0.7, g=9.81, k5=1e8, c6=2e5).as_tuple()
    worst = 0.0
    for i, (q, qd, f, F_cyl) in enumerate(random_states(200)):
        python = [0.0] * 5
        _kernel.accelerations_into(q.tolist() + qd.tolist(), f.tolist(), F_cyl.tolist(), p, python)
        c = c_kernel.accelerations(q, qd, f, F_cyl, p)
        worst = max(worst, peak_relative_error(c, python, f"state {i}"))
    print(f"C vs Python accelerations, max |difference| / max |qdd| over 200 states: {worst:.3g}")
    assert worst <= 1e-12


def test_c_observables_equal_the_python_kernel_at_random_states(c_kernel):
    p = ShearerParams().replace(g=9.81, k6=3e7, c5=1e5).as_tuple()
    states = random_states(50, seed=7)
    x = np.array([np.concatenate([q, qd]) for q, qd, _, _ in states])
    c = c_kernel.observe(x, p, len(OBSERVABLES))
    for row, (q, qd, _, _) in zip(c, states):
        python = [0.0] * len(OBSERVABLES)
        _kernel.observables_into(q.tolist() + qd.tolist(), p, python)
        np.testing.assert_allclose(row, python, rtol=1e-12, atol=1e-12 * np.max(np.abs(python)))


def test_c_rk4_over_one_second_equals_simulate(c_kernel):
    """Same steps, same stage loads: the states agree to 1e-10 relative (in practice bit for bit)."""
    params, loads, dt = ShearerParams(), HarmonicLoads(), 1e-4
    n, times = stage_times(1.0, dt)
    x_end, states = c_kernel.integrate(np.zeros(10), dt, n, sample_loads(loads, times), np.zeros(N_PORT),
                                       params.as_tuple(), every=10)
    result = simulate(params, loads, 1.0, dt, every=10, backend="python")
    reference = np.hstack([result.q, result.qd])
    scale = np.max(np.abs(reference), axis=0)
    error = np.max(np.abs(states - reference), axis=0) / scale
    print(f"C RK4 vs simulate over 1 s, max relative difference {error.max():.3g}, "
          f"bit-identical: {np.array_equal(states, reference)}")
    assert states.shape == reference.shape
    assert np.all(error <= 1e-10), error
    np.testing.assert_array_equal(x_end, states[-1])


def test_the_c_source_is_the_kernel_translated_not_a_second_derivation():
    """Every assignment of the committed accelerations_into and observables_into appears in
    the C source with the same right-hand side (the C is printed from the same cse)."""
    c_lines = {line.strip().removeprefix("const double ").rstrip(";")
               for line in codegen_c.generate_c().splitlines()}
    for function in (_kernel.accelerations_into, _kernel.observables_into):   # the port's lines are in the first
        python = read_assignments(function)
        missing = [line for line in python if line not in c_lines]
        assert len(python) > 100 and not missing, (function.__name__, missing[:5])


def test_the_translation_refuses_what_c_would_read_differently():
    for line in ("    t1 = x**2", "    t1 = abs(x)", "    t1 = a if b else c", "    t1 = x % 2"):
        with pytest.raises(ValueError, match="C"):
            equations.c_statement(line)


def test_the_c_drivers_are_integrators_bit_for_bit(c_kernel):
    """integrate_into and observe_into in the benchmark C are integrator.py's, translated: the same
    bits as the Python functions, with a held port (F_cyl, the strokes, tau_arm) and every-th rows."""
    from compare import assert_same_bits
    from shearer_core import integrator

    params, loads, dt = ShearerParams().replace(g=9.81, k3=2.1e6), HarmonicLoads(), 1e-4
    n, times = stage_times(0.05, dt)
    table = sample_loads(loads, times)
    port = [3e3, -2e3, 1e5, 50.0, 1e5, 40.0, 1e-3, 0.0, -1e-3, 0.0, 400.0, -300.0]
    x_end, states = c_kernel.integrate(np.zeros(10), dt, n, table, port, params.as_tuple(), every=7)
    x = [0.0] * 10
    python = [[0.0] * 10 for _ in range(n // 7 + 1)]
    integrator.integrate_into(x, dt, n, table.tolist(), port, params.as_tuple(), 7, python, [0.0] * 10,
                              [[0.0] * 10 for _ in range(6)])
    assert_same_bits(states, np.array(python), "states")
    assert_same_bits(x_end, np.array(x), "final state")
    observed = [[0.0] * len(OBSERVABLES) for _ in python]
    integrator.observe_into(python, len(python), params.as_tuple(), observed)
    assert_same_bits(c_kernel.observe(states, params.as_tuple()), np.array(observed), "observables")
