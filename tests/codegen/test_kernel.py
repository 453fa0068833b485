"""The generated kernel against an independent re-derivation and against its own source.

The independent model (tests/independent_derivation.py) is built with
sympy.physics.mechanics from frames, bodies and point forces; agreement to
rounding error at random states, loads and parameter sets means the committed
kernel implements the spec's model, not merely that it was generated faithfully.
"""
from __future__ import annotations

import math
import re

import numpy as np
import pytest

import independent_derivation as independent
from compare import assert_same_bits
from shearer_core import OBSERVABLES, ShearerParams, accelerations, observables
from shearer_codegen import codegen
from shearer_core.integrator import N_INPUTS, N_PORT

# Random parameters test the algebra, not a machine (g in -20..20, c3 near 0): no unit-slip warnings.
pytestmark = pytest.mark.filterwarnings("ignore::shearer_core.params.PlausibilityWarning")

N_CASES = 20
TOLERANCE = 1e-12


@pytest.fixture(scope="module")
def mechanics():
    return independent.derive()


@pytest.fixture(scope="module")
def numeric(mechanics):
    return independent.NumericModel(mechanics)


def random_params(rng, gravity=True) -> ShearerParams:
    """A valid, deliberately asymmetric parameter set around the paper's values."""
    base = ShearerParams()
    changes = {}
    for name, value in base.as_dict().items():
        if name in ("alpha1", "alpha2"):
            changes[name] = rng.uniform(0.1, 1.4)
        elif name == "g":
            changes[name] = rng.choice([0.0, 9.81, rng.uniform(-20.0, 20.0)]) if gravity else 0.0
        elif name in ("k5", "k6"):      # the traction element, default 0: around its guided 1e8
            changes[name] = rng.choice([0.0, rng.uniform(1e5, 3e8)])
        elif name in ("c5", "c6"):
            changes[name] = rng.choice([0.0, rng.uniform(1e3, 5e5)])
        elif name.startswith("c"):
            changes[name] = value * rng.uniform(0.0, 5.0)
        else:
            changes[name] = value * rng.uniform(0.5, 1.5)
    return base.replace(**changes)


def random_state(rng, params):
    """q, qd and loads with both walking units well clear of collapse."""
    h, R = params.h, params.R
    q = np.array([rng.uniform(-0.3, 0.3) * h, rng.uniform(-0.2, 0.2) * h,
                  rng.uniform(-0.2, 0.2) * h / R, rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3)])
    qd = rng.uniform(-1.0, 1.0, 5)
    f = rng.uniform(-3000.0, 3000.0, 4)
    return q, qd, f


def relative_error(value, reference):
    return np.linalg.norm(np.asarray(value) - reference) / np.linalg.norm(reference)


def cases(seed, n=N_CASES):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        params = random_params(rng)
        yield (params, *random_state(rng, params))


def test_kernel_accelerations_equal_independent_lagrangian_mechanics(numeric):
    worst = 0.0
    for params, q, qd, f in cases(seed=1):
        expected = numeric.accelerations(q, qd, f, params)
        error = relative_error(accelerations(q, qd, f, params), expected)
        worst = max(worst, error)
        assert error < TOLERANCE, f"q={q}, qd={qd}, f={f}, {params}: relative error {error:.3g}"
    print(f"worst relative acceleration error vs independent derivation: {worst:.3g}")


def test_kernel_accelerations_equal_fresh_derivation():
    committed, rng = independent.CommittedDerivation(), np.random.default_rng(2)
    for params, q, qd, f in cases(seed=2):
        port = random_port(rng)
        expected = committed.accelerations(q, qd, f, params, port)
        error = relative_error(accelerations(q, qd, f, params, port[:10], tau_arm=port[10:]), expected)
        assert error < TOLERANCE, f"q={q}, qd={qd}, {params}: relative error {error:.3g}"


def test_external_cylinder_force_is_a_force_along_the_cylinder(numeric):
    rng = np.random.default_rng(3)
    for params, q, qd, f in cases(seed=3, n=8):
        F_cyl = rng.uniform(-5e4, 5e4, 2)
        with_force = accelerations(q, qd, f, params, F_cyl)
        expected = numeric.accelerations(q, qd, f, params, F_cyl)
        assert relative_error(with_force, expected) < TOLERANCE
        # The input must matter, or the comparison above proves nothing about it.
        change = with_force - accelerations(q, qd, f, params)
        expected_change = expected - numeric.accelerations(q, qd, f, params)
        assert relative_error(change, expected_change) < 1e-9


def random_port(rng):
    """F_cyl1 F_cyl2, K_cyl1 C_cyl1 K_cyl2 C_cyl2, s_k1 s_dot_k1 s_k2 s_dot_k2, tau_arm1 tau_arm2."""
    return np.concatenate([rng.uniform(-5e4, 5e4, 2), rng.uniform(-3e6, 3e6, 4) * (1, 1e-3, 1, 1e-3),
                           rng.uniform(-0.02, 0.02, 4) * (1, 10, 1, 10), rng.uniform(-5e4, 5e4, 2)])


def test_impedance_port_is_its_force_law_along_the_cylinder(numeric):
    """F_i = F_cyl_i + K_cyl_i (s - s_k_i) + C_cyl_i (s_dot - s_dot_k_i) along cylinder i, with
    s, s_dot the independent model's cylinder length change and rate, as a point force pair."""
    rng = np.random.default_rng(9)
    for params, q, qd, f in cases(seed=9, n=10):
        port = random_port(rng)[:10]   # the hydraulic port (the independent model has no arm torques)
        ref = numeric.observables(q, qd, params)
        F = [port[i] + port[2 + 2 * i] * (ref["s"][2 + i] - port[6 + 2 * i])
             + port[3 + 2 * i] * (ref["s_dot"][2 + i] - port[7 + 2 * i]) for i in range(2)]
        expected = numeric.accelerations(q, qd, f, params, F)
        ours = accelerations(q, qd, f, params, port)
        assert relative_error(ours, expected) < TOLERANCE
        # The impedance terms must matter, or this proves nothing about them.
        held = accelerations(q, qd, f, params, port[:2])
        assert relative_error(held, ours) > 1e-6


def test_cylinder_geometry_reproduces_spec_deformation(numeric):
    """The base point (rocker point at phi = 0) - b t gives the spec's s3, s4 formula."""
    rng = np.random.default_rng(4)
    for params, q, qd, _ in cases(seed=4, n=10):
        q = q.copy()
        q[3:] = rng.uniform(-1.0, 1.0, 2)
        s = numeric.observables(q, qd, params)["s"]
        for s_j, phi, R_i, b_i in ((s[2], q[3], params.R1, params.b1),
                                   (s[3], q[4], params.R2, params.b2)):
            spec = math.sqrt(R_i ** 2 * (1 - math.cos(phi)) ** 2 + (b_i + R_i * math.sin(phi)) ** 2) - b_i
            assert s_j == pytest.approx(spec, rel=1e-12, abs=1e-14 * b_i)


def test_observables_equal_independent_derivation(numeric):
    for params, q, qd, _ in cases(seed=5):
        ours = observables(q, qd, params)
        ref = numeric.observables(q, qd, params)
        rest = numeric.observables(np.zeros(5), np.zeros(5), params)["drum_xy"]
        named = {
            "s": ([ours[f"s{j}"] for j in range(1, 5)], ref["s"][:4]),
            "s_dot": ([ours[f"s{j}_dot"] for j in range(1, 5)], ref["s_dot"][:4]),
            "traction forces": ([ours["F_trac1"], ours["F_trac2"]],
                                [params.k5 * ref["s"][4] + params.c5 * ref["s_dot"][4],
                                 params.k6 * ref["s"][5] + params.c6 * ref["s_dot"][5]]),
            "drum displacement": ([ours[n] for n in ("drum1_x", "drum1_y", "drum2_x", "drum2_y")],
                                  ref["drum_xy"] - rest),
            "drum velocity": ([ours[n] for n in ("drum1_vx", "drum1_vy", "drum2_vx", "drum2_vy")],
                              ref["drum_v"]),
            "T": (ours["E_kin"], ref["T"]),
            "U": (ours["E_pot"], ref["U"]),
        }
        for what, (value, expected) in named.items():
            if what == "traction forces" and not np.any(expected):
                assert value == [0.0, 0.0]
                continue
            error = relative_error(value, expected)
            assert error < TOLERANCE, f"{what} at q={q}, qd={qd}: relative error {error:.3g}"


def test_the_state_checks_lengths_are_the_observables_s1_to_s4_bit_for_bit():
    """state_lengths_into (what check_state reads) is its own cse group: it must give the bits
    of observables_into's s1..s4, or simulate's check and the doStep's could decide apart."""
    from shearer_core import _kernel, backend

    engines = [("python", _kernel.state_lengths_into, _kernel.observables_into)]
    compiled = backend.get("numba")
    if compiled.name == "numba":   # the function as the backend binds it, compiled on its own
        import numba
        lengths = backend._rebound(numba.njit(cache=False), _kernel.state_lengths_into, **compiled.libm)
        engines.append(("numba", lengths, compiled.observables_into))
    rng = np.random.default_rng(11)
    for params, q, qd, _ in cases(seed=13, n=200):
        q = q.copy()
        q[2:] = rng.uniform(-1.2, 1.2, 3)   # past pi/4: the argument reduction too
        p, x = np.array(params.as_tuple()), np.concatenate([q, qd])
        for name, lengths_into, observables_into in engines:
            lengths, obs = np.zeros(4), np.zeros(len(OBSERVABLES))
            if name == "python":
                lengths, obs = [0.0] * 4, [0.0] * len(OBSERVABLES)
            lengths_into(x, p, lengths)
            observables_into(x, p, obs)
            assert_same_bits(np.array(lengths), np.array(obs[:4]), f"{name} s1..s4 at q={q}")


def test_random_cases_exercise_the_traction_element():
    """Else the comparisons above would say nothing about it."""
    with_traction = [p for p, *_ in cases(seed=1) if p.k5 and p.c5] + [p for p, *_ in cases(seed=5) if p.k6]
    assert len(with_traction) >= 5


# --- Without the traction element and the port's impedance: today's kernel, bit for bit ----

def _kernel_module(name, **flags):
    import types
    from shearer_codegen import derivation
    module = types.ModuleType(name)
    exec(compile(codegen.generate(derivation.derive(**flags)), name, "exec"), module.__dict__)
    return module


@pytest.fixture(scope="module")
def paper_kernel():
    """The kernel of the paper's model with a held-force port (no traction element, no impedance)."""
    return _kernel_module("paper_kernel", traction=False, impedance=False)


@pytest.fixture(scope="module")
def held_force_kernel():
    """The kernel with the traction element and a held-force port (no impedance)."""
    return _kernel_module("held_force_kernel", impedance=False)


def _same_bits(kernel, reference, params, rng, n=200, seed=8):
    """Count the states at which kernel and reference differ in any bit (accelerations
    with a held-force port, K_cyl = C_cyl = 0 but arbitrary s_k, and observables)."""
    from shearer_core import _kernel
    mismatches = 0
    for _, q, qd, f in cases(seed=seed, n=n):
        port = random_port(rng)
        port[2:6] = 0.0
        p = params.as_tuple()
        ours, ref = [0.0] * 5, [0.0] * 5
        kernel.accelerations_into(q.tolist() + qd.tolist(), f.tolist(), port.tolist(), p, ours)
        reference.accelerations_into(q.tolist() + qd.tolist(), f.tolist(), port.tolist(), p, ref)
        obs, ref_obs = [0.0] * len(OBSERVABLES), [0.0] * len(OBSERVABLES)
        _kernel.observables_into(q.tolist() + qd.tolist(), p, obs)
        reference.observables_into(q.tolist() + qd.tolist(), p, ref_obs)
        mismatches += (ours != ref) + (obs != ref_obs)
    return mismatches


def test_without_traction_and_impedance_the_kernel_is_the_papers_bit_for_bit(paper_kernel):
    from shearer_core import _kernel
    rng = np.random.default_rng(8)
    for params, *_ in cases(seed=18, n=5):
        paper = params.replace(k5=0.0, k6=0.0, c5=0.0, c6=0.0)
        assert _same_bits(_kernel, paper_kernel, paper, rng, n=40) == 0
    # ...and the element is not zero when it is set (the comparison could pass vacuously otherwise).
    q, qd, f = (0.01, 0.0, 0.001, 0.002, 0.0), (0.1, 0, 0, 0, 0), (800.0,) * 4
    guided = ShearerParams(k5=1e8, k6=1e8, c5=2e5, c6=2e5).as_tuple()
    ours, paper = [0.0] * 5, [0.0] * 5
    _kernel.accelerations_into(q + qd, f, [0.0] * N_PORT, guided, ours)
    paper_kernel.accelerations_into(q + qd, f, [0.0] * N_PORT, guided, paper)
    assert abs(ours[0] - paper[0]) > 100.0


def test_with_K_and_C_zero_the_port_is_the_held_force_bit_for_bit(held_force_kernel):
    from shearer_core import _kernel
    rng = np.random.default_rng(10)
    for params, *_ in cases(seed=19, n=5):   # traction element on in most
        assert _same_bits(_kernel, held_force_kernel, params, rng, n=40) == 0
    # ...and K, C do act in the committed kernel (else the comparison is vacuous).
    port = random_port(rng)
    q, qd, f = (0.01, 0.0, 0.001, 0.2, -0.1), (0.1, 0, 0, 0.3, 0.2), (800.0,) * 4
    ours, held = [0.0] * 5, [0.0] * 5
    _kernel.accelerations_into(q + qd, f, port.tolist(), ShearerParams().as_tuple(), ours)
    held_force_kernel.accelerations_into(q + qd, f, port.tolist(), ShearerParams().as_tuple(), held)
    assert ours[3] != held[3] and ours[4] != held[4]


def _integrate_with(kernel):
    from shearer_core import backend, integrator
    ident = lambda function: function   # noqa: E731 - _rebound's "compiler": none
    derivative = backend._rebound(ident, integrator.derivative_into, accelerations_into=kernel.accelerations_into)
    rk4 = backend._rebound(ident, integrator.rk4_step, derivative_into=derivative)
    return (backend._rebound(ident, integrator.integrate_into, rk4_step=rk4),
            backend._rebound(ident, integrator.advance_held, rk4_step=rk4,
                             port_strokes_into=kernel.port_strokes_into))


def test_without_traction_the_30_s_paper_trajectory_is_the_papers_bit_for_bit(paper_kernel):
    """The committed kernel vs the paper kernel through the very same RK4 code."""
    from shearer_core import HarmonicLoads, simulate
    from shearer_core.simulation import sample_loads, stage_times
    paper_integrate, _ = _integrate_with(paper_kernel)
    params, dt = ShearerParams(), 1e-3
    ours = simulate(params, HarmonicLoads(), 30.0, dt, backend="python")
    n, times = stage_times(30.0, dt)
    out = [[0.0] * 10 for _ in range(n + 1)]
    paper_integrate([0.0] * 10, dt, n, sample_loads(HarmonicLoads(), times).tolist(), [0.0] * N_PORT,
                    params.as_tuple(), 1, out, [0.0] * 10, [[0.0] * 10 for _ in range(6)])
    assert np.max(np.abs(ours.q[:, 3])) > 1e-4          # it moved
    assert_same_bits(np.hstack([ours.q, ours.qd]), np.array(out), "states")


def test_a_held_force_stepper_run_is_the_held_force_kernels_bit_for_bit(held_force_kernel):
    """External hydraulics with K_cyl = C_cyl = 0 over 1 s of 1 ms steps (traction on)."""
    from shearer_core.stepper import HeldInputStepper
    _, advance = _integrate_with(held_force_kernel)
    params = ShearerParams(k5=1e8, k6=1e8, c5=2e5, c6=2e5)
    stepper = HeldInputStepper(params, None, 5e-4, external_hydraulics=True, backend="python")
    values = dict(params.as_dict(), k3=0.0, k4=0.0, c3=0.0, c4=0.0)    # the cylinders are outside
    x, port, p = [0.0] * 10, [0.0] * N_PORT, tuple(values.values())
    x_new, work = [0.0] * 10, [[0.0] * N_PORT for _ in range(12)]
    for k in range(1000):
        loads = (800.0 + 500.0 * math.sin(6e-3 * k), 800.0, 800.0, 800.0 + 500.0 * math.cos(6e-3 * k))
        F = (-(2e6 * stepper.outputs[12] + 1e3 * stepper.outputs[16]), 3e3 * math.sin(1e-2 * k))
        stepper.step(k * 1e-3, 1e-3, loads, F)
        port[0], port[1] = F
        advance(x, 5e-4, 2, list(loads), [0.0] * 2 * N_INPUTS, 0, port, p, x_new, work, 6)
        assert stepper.x == x, k
    assert max(abs(v) for v in x[3:5]) > 1e-4


def test_committed_kernel_hash_matches_its_sources():
    assert codegen.committed_header_hash() == codegen.source_hash(), \
        "shearer_core/_kernel.py is stale: run python -m shearer_codegen.codegen"


def _kernel_sympy_version():
    for line in codegen.KERNEL_PATH.read_text().splitlines()[:6]:
        if line.startswith("# sympy-version: "):
            return line.split(": ", 1)[1].strip()
    return None


def _pinned_sympy_version():
    pyproject = (codegen.KERNEL_PATH.parent.parent / "pyproject.toml").read_text()
    pins = re.findall(r'"sympy==([^"]+)"', pyproject)
    assert len(pins) == 1, f"pyproject.toml must pin sympy exactly once (found {pins})"
    return pins[0]


def test_the_kernel_was_generated_by_the_pinned_and_installed_sympy():
    """Another sympy may print other (equally valid) code: the pin keeps the check below exact."""
    import sympy
    assert _kernel_sympy_version() == _pinned_sympy_version(), \
        "regenerate the kernel (make regen) with the sympy pyproject.toml pins, or fix the pin"
    assert sympy.__version__ == _pinned_sympy_version(), \
        f"sympy {sympy.__version__} installed, pyproject.toml pins {_pinned_sympy_version()}: run make venv"


def test_regenerating_the_kernel_reproduces_the_committed_text():
    assert codegen.generate() == codegen.KERNEL_PATH.read_text()
