"""Input derivatives in the doStep (issue 20): every engine gives the same bits, a
derivative is checked like an input, zero is the held step, and extrapolated loads
converge to the continuous-load solution with order two in H."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from shearer_core import HarmonicLoads, ShearerParams, accelerations, dostep
from shearer_core.stepper import HeldInputStepper, StepError

from dostep_engines import engines


def load_rates(loads: HarmonicLoads, t, order=1):
    """d^order f_i / dt^order of F0_i + F_i sin(omega_i t + beta_i), written out here."""
    return [F * w ** order * math.sin(w * t + b + order * math.pi / 2)
            for F, w, b in zip(loads.F, loads.omega, loads.beta)]


PORT_PARAMS = ShearerParams.guided(k5=1e8, k6=1e8, c5=2e5, c6=2e5)


def port_run(engine, steps=120, H=1.5e-3, max_step=5e-4, orders=2):
    """An external-hydraulics run (3 substeps a step) with every rated input moving:
    loads and the port's F_cyl extrapolated to order `orders`; the outputs of every step."""
    stepper = HeldInputStepper(PORT_PARAMS, None, max_step, external_hydraulics=True, backend=engine)
    loads, rows = HarmonicLoads(), []
    for k in range(steps):
        t = k * H
        s3, s3_dot = stepper.outputs[12], stepper.outputs[16]
        F = (-(2e6 * s3 + 1e3 * s3_dot), 3e3 * math.sin(20 * t))
        F_rates = [(-2e6 * s3_dot + 5e2, 6e4 * math.cos(20 * t)), (1e5, -1.2e6 * math.sin(20 * t))]
        stepper.step(t, H, loads(t), F, (-2e6, -1e6), (-1e3, -2e3),
                     load_derivatives=[load_rates(loads, t, order) for order in range(1, orders + 1)],
                     F_cyl_derivatives=F_rates[:orders])
        rows.append(list(stepper.outputs))
    return rows


@pytest.mark.parametrize("orders", [1, 2])
def test_every_engine_gives_the_same_bits_with_derivatives(c_engine, orders):
    runs = {name: port_run(engine, orders=orders) for name, engine in engines(c_engine).items()}
    held = port_run("python", orders=0)
    assert runs["python"][-1] != held[-1]   # the derivatives moved the answer
    for name, rows in runs.items():
        assert rows == runs["python"], name


def test_zero_derivatives_are_the_held_step_bit_for_bit(c_engine):
    """Zero derivatives given, and none (C: NULL), are today's held step."""
    for name, engine in engines(c_engine).items():   # the port on: its impedance acts about the strokes
        held = HeldInputStepper(PORT_PARAMS, None, 5e-4, external_hydraulics=True, backend=engine)
        zero = HeldInputStepper(PORT_PARAMS, None, 5e-4, external_hydraulics=True, backend=engine)
        for k in range(50):
            loads, F, K, C = HarmonicLoads()(k * 1e-3), (3e3, -2e3), (-2e6, -1e6), (-1e3, -2e3)
            held.step(k * 1e-3, 1e-3, loads, F, K, C)
            zero.step(k * 1e-3, 1e-3, loads, F, K, C, load_derivatives=[(0.0,) * 4, (0.0,) * 4],
                      F_cyl_derivatives=[(0.0, 0.0), (0.0, 0.0)])
        assert zero.x == held.x == reference_run(), name
    x, out, where = c_engine.vector([0.0] * 10), c_engine.zeros(dostep.N_OUTPUTS), c_engine.index()
    inputs, p = c_engine.vector(list(HarmonicLoads()(0.0)) + [0.0] * 8), c_engine.params(ShearerParams().as_tuple())
    assert c_engine.do_step(x, 1e-3, 2, inputs, None, p, False, out, c_engine.work(), where) == dostep.OK
    stepper = HeldInputStepper(ShearerParams(), None, 5e-4, backend=c_engine)
    stepper.step(0.0, 1e-3, HarmonicLoads()(0.0))
    assert x[:] == stepper.x


def reference_run():
    """The run of test_zero_derivatives_are_the_held_step_bit_for_bit on integrator.rk4_step
    itself, the port held at the strokes of each step's start: what the held step was before
    derivatives existed."""
    from shearer_core import _kernel, integrator
    p = list(PORT_PARAMS.as_tuple())
    for name in ("k3", "k4", "c3", "c4"):   # the cylinders are the port's
        p[_kernel.PARAMETERS.index(name)] = 0.0
    x, x_new, work = [0.0] * 10, [0.0] * 10, [[0.0] * 10 for _ in range(6)]
    for k in range(50):
        loads = list(HarmonicLoads()(k * 1e-3))
        port = [3e3, -2e3, -2e6, -1e3, -1e6, -2e3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # no arm torques
        _kernel.port_strokes_into(x, p, work[4])
        port[6:10] = work[4][0:4]
        for _ in range(2):
            integrator.rk4_step(x, 5e-4, loads, loads, loads, port, port, port, p, x_new, work)
            x[:] = x_new
    return x


def rk4_by_hand(params, x, h, n, stage_loads):
    """n RK4 substeps of h, loads at t_k + tau from stage_loads(tau): the textbook scheme,
    with the stage times (j + c) h."""
    x = np.array(x, dtype=float)

    def rhs(y, tau):
        return np.concatenate([y[5:], accelerations(y[:5], y[5:], stage_loads(tau), params)])
    for j in range(n):
        k1 = rhs(x, j * h)
        k2 = rhs(x + 0.5 * h * k1, (j + 0.5) * h)
        k3 = rhs(x + 0.5 * h * k2, (j + 0.5) * h)
        k4 = rhs(x + h * k3, (j + 1) * h)
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def test_each_stage_sees_the_taylor_polynomial_of_its_time():
    """One doStep of 4 substeps against RK4 written out with u + u' tau + u'' tau^2 / 2."""
    params = ShearerParams.guided()
    x0 = [0.001, -0.002, 0.003, 0.01, -0.02, 0.1, -0.2, 0.3, 0.4, -0.5]
    u, d1, d2 = np.array([800.0, 1300.0, -700.0, 900.0]), np.array([3e5, -2e5, 1e5, 4e5]), np.array([-3e7, 2e7, 5e7, 1e7])
    stepper = HeldInputStepper(params, x0, 2.5e-4, backend="python")
    stepper.step(0.0, 1e-3, u, load_derivatives=[d1, d2])
    ours = rk4_by_hand(params, x0, 2.5e-4, 4, lambda tau: u + d1 * tau + d2 * tau ** 2 / 2)
    held = rk4_by_hand(params, x0, 2.5e-4, 4, lambda tau: u)
    scale = np.abs(ours - held)
    assert np.all(scale > 1e-12)   # the extrapolation matters at this size
    assert np.all(np.abs(np.array(stepper.x) - ours) <= 1e-9 * scale), np.abs(np.array(stepper.x) - ours) / scale


# --- refusals: like the inputs, named ---------------------------------------------------

@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("index", range(len(dostep.RATED)))
@pytest.mark.parametrize("value, status, words", [
    (math.nan, dostep.DERIVATIVE_NOT_FINITE, "is not finite"),
    (-math.inf, dostep.DERIVATIVE_NOT_FINITE, "is not finite"),
    (3e18, dostep.DERIVATIVE_TOO_LARGE, "is beyond any physical value")])
def test_a_bad_derivative_is_refused_by_name_in_every_engine(c_engine, order, index, value, status, words):
    name = dostep.DERIVATIVE_NAMES[(order - 1) * dostep.N_INPUTS + index]
    assert name == (f"der({dostep.INPUTS[index]})" if order == 1 else f"der({dostep.INPUTS[index]},2)")
    for engine_name, engine in engines(c_engine).items():
        derivatives = engine.zeros(dostep.N_DERIVATIVES)
        derivatives[(order - 1) * dostep.N_INPUTS + index] = value
        x, out, where = engine.vector([0.0] * 10), engine.zeros(dostep.N_OUTPUTS), engine.index()
        inputs = engine.vector([800.0] * 4 + [1e3, -1e3, -2e6, -1e3, -2e6, -1e3, 2e3, -1e3])
        got = engine.do_step(x, 1e-3, 1, inputs, derivatives, engine.params(PORT_PARAMS.as_tuple()), True, out,
                             engine.work(), where)
        assert (got, int(where[0])) == (status, (order - 1) * dostep.N_INPUTS + index), engine_name
        assert engine.tolist(x) == [0.0] * 10, engine_name
        stepper = HeldInputStepper(PORT_PARAMS, None, 1e-3, external_hydraulics=True, backend=engine)
        rows = [[0.0] * len(dostep.RATED) for _ in range(order)]
        rows[order - 1][index] = value
        with pytest.raises(StepError) as refused:
            stepper.step(0.0, 1e-3, (800.0,) * 4, (1e3, -1e3), load_derivatives=[r[:4] for r in rows],
                         F_cyl_derivatives=[r[4:] for r in rows])
        message = str(refused.value)
        assert f"input {name} = " in message and words in message, message
        if status == dostep.DERIVATIVE_TOO_LARGE:
            assert f"{dostep.DERIVATIVE_UNITS[(order - 1) * dostep.N_INPUTS + index]} " in message, message
        assert stepper.x == [0.0] * 10 and stepper.time == 0.0


def test_the_limits_are_inclusive_and_unused_derivatives_are_not_read(c_engine):
    for name, engine in engines(c_engine).items():
        def status(slot, value, external):
            derivatives = engine.zeros(dostep.N_DERIVATIVES)
            derivatives[slot] = value
            x, out, where = engine.vector([0.0] * 10), engine.zeros(dostep.N_OUTPUTS), engine.index()
            inputs = engine.vector([800.0] * 4 + [1e3, -1e3, -2e6, -1e3, -2e6, -1e3, 2e3, -1e3])
            return engine.do_step(x, 1e-6, 1, inputs, derivatives, engine.params(PORT_PARAMS.as_tuple()), external,
                                  out, engine.work(), where)
        assert status(0, -dostep.MAX_INPUT_DERIVATIVE[0], False) == dostep.OK, name
        assert status(dostep.N_INPUTS, dostep.MAX_INPUT_DERIVATIVE[1], False) == dostep.OK, name
        assert status(4, math.nan, False) == dostep.OK, name   # der(F_cyl1): the port is not in use
        assert status(4, math.nan, True) == dostep.DERIVATIVE_NOT_FINITE, name
        unused = (6, 7, 8, 9, dostep.ARM, dostep.ARM + 1)   # K_cyl*, C_cyl*, tau_arm*: held, never taken
        for slot in unused + tuple(dostep.N_INPUTS + i for i in unused):
            assert status(slot, math.nan, True) == dostep.OK, (name, slot)


def test_a_third_order_is_refused_naming_what_was_given():
    stepper = HeldInputStepper(ShearerParams(), None, 1e-3, backend="python")
    with pytest.raises(ValueError, match="load_derivatives: 3 orders given, at most 2"):
        stepper.step(0.0, 1e-3, (800.0,) * 4, load_derivatives=[(0.0,) * 4] * 3)
    assert stepper.time == 0.0


# --- the physics: loads between communication points (issue 20's numbers) ---------------

T_END, H_VALUES = 10.0, (4e-3, 2e-3, 1e-3, 5e-4)
COMPARED_EVERY = 4e-3   # s: the points every H's run has


@pytest.fixture(scope="module")
def continuous_reference():
    """The guided preset from rest under the harmonic loads as continuous functions of
    time: scipy's DOP853 at tight tolerances on the core's accelerations."""
    params, loads = ShearerParams.guided(), HarmonicLoads()
    t = np.linspace(0.0, T_END, round(T_END / COMPARED_EVERY) + 1)

    def rhs(_, x):
        return np.concatenate([x[5:], accelerations(x[:5], x[5:], loads(_), params)])
    solution = solve_ivp(rhs, (0.0, T_END), np.zeros(10), method="DOP853", t_eval=t, rtol=1e-12, atol=1e-15)
    assert solution.success, solution.message
    return solution.y.T


def stepped(engine, H, orders):
    """The core stepper over T_END in steps of H (one RK4 substep each), the loads'
    exact derivatives up to `orders` given at each step's start; states every 4 ms."""
    loads = HarmonicLoads()
    stepper = HeldInputStepper(ShearerParams.guided(), None, H, backend=engine)
    every, rows = round(COMPARED_EVERY / H), [stepper.x]
    for k in range(round(T_END / H)):
        t = k * H
        stepper.step(t, H, loads(t), load_derivatives=[load_rates(loads, t, order) for order in range(1, orders + 1)])
        if (k + 1) % every == 0:
            rows.append(stepper.x)
    return np.array(rows)


def range_error(states, reference):
    """max |x - x_ref| / (max x_ref - min x_ref), per coordinate (q: the first five)."""
    span = reference.max(axis=0) - reference.min(axis=0)
    return (np.abs(states - reference).max(axis=0) / span)[:5]


def test_first_derivatives_bring_the_guided_run_to_the_continuous_solution(c_engine, continuous_reference):
    errors = {H: range_error(stepped(c_engine, H, 1), continuous_reference).max() for H in H_VALUES}
    held = range_error(stepped(c_engine, 1e-3, 0), continuous_reference).max()
    orders = [math.log2(a / b) for a, b in zip(list(errors.values()), list(errors.values())[1:])]
    print(f"guided, {T_END:g} s, vs DOP853, max over q of |error| / range: held loads at 1 ms {held:.3g}; "
          f"first derivatives at H = {list(errors)}: {[f'{e:.3g}' for e in errors.values()]}, "
          f"observed orders {[f'{p:.3f}' for p in orders]}")
    assert held > 1e-3                # issue 20: 2.3e-3
    assert errors[1e-3] <= 1e-5       # issue 20's bound
    assert min(orders) >= 1.9, orders
