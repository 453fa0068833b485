"""The closed cutting loop's guard (issue 25 item 1, as simulate's open loop): the first state the doStep's
check refuses stops the run with a SimulationError naming the time, the coordinate and the likely cause,
and its .partial holds the rows before it, loads and drum torques too, with the bits of a shorter run."""
from __future__ import annotations

import re

import numpy as np
import pytest

from shearer_core import ShearerParams, SimulationError, simulate, state_problem
from shearer_core import simulation
from shearer_core.cutting import PickLoads
from shearer_core.cutting_loop import closed_loop_fastest_mode
from shearer_core.model import accelerations, observables

GUIDED, MACHINE = ShearerParams.guided(), ShearerParams.machine()
DRUMS = ("drum1_x", "drum1_y", "drum2_x", "drum2_y")

FAILING = {   # (params, picks, t_end, dt, what the message must name); every stop falls before T = 2/3 s
    # guided, fastest mode 263 1/s: |lambda| dt = 3.16 > 2.8
    "dt-against-the-fastest-mode": (GUIDED, PickLoads.for_machine(GUIDED, cutting_resistance=1e3), 6.0, 0.012,
                                    ("beyond RK4", "dt = 0.012 s", "with its picks' stiffness")),
    # (rocker 2 at 0.24 s with the drives' reaction acting on the arms; rocker 1 at 0.28 s without it)
    "machine-dt": (MACHINE, PickLoads.for_machine(MACHINE), 6.0, 0.02, ("rocker 2", "beyond RK4")),
    # the paper-size machine under the spec's 200 kN/m coal: 48 kN on a 200 kg drum leaves the bounds
    "huge-cutting-resistance": (GUIDED, PickLoads.for_machine(GUIDED, cutting_resistance=2e5), 1.0, 1e-3,
                                ("walking unit 1", "the motion itself", "regenerative stability boundary")),
}


def _drums(params, x):
    values = observables(x[:5], x[5:], params)
    return [values[name] for name in DRUMS]


def _rk4_by_hand(params, picks, x, t, dt, d0):
    """One closed-loop RK4 step by hand with the public model (t + dt < T: d(t - T) = d(t_0) = d0)."""
    ks, stage = [], x
    for c in (0.0, 0.5, 0.5, 1.0):
        if ks:
            stage = x + c * dt * ks[-1]
        f = picks.evaluate(t + c * dt, _drums(params, stage), d0)[:4]
        ks.append(np.concatenate([stage[5:], accelerations(stage[:5], stage[5:], f, params)]))
    return x + dt / 6 * (ks[0] + 2 * ks[1] + 2 * ks[2] + ks[3])


def _first_words(problem):
    """A state_problem text up to its first figure (the coordinate and the check)."""
    return re.split(r"[-\d]", problem, maxsplit=1)[0]


@pytest.mark.parametrize("case", FAILING)
def test_a_diverging_closed_loop_stops_at_the_first_refused_state_named(case):
    params, picks, t_end, dt, words = FAILING[case]
    with pytest.raises(SimulationError) as caught:
        simulate(params, picks, t_end, dt)
    error, partial = caught.value, caught.value.partial
    kept = partial.t.size
    assert error.time == kept * dt and error.time < picks.pass_period
    for x in np.hstack([partial.q, partial.qd]):           # every kept row passes the check ...
        assert state_problem(x[:5], x[5:], params) is None
    refused = _rk4_by_hand(params, picks, np.concatenate([partial.q[-1], partial.qd[-1]]), partial.t[-1], dt,
                           _drums(params, np.zeros(10)))                        # ... and the next state, by hand, does not
    assert _first_words(state_problem(refused[:5], refused[5:], params)) == _first_words(error.problem)
    message = str(error)
    for word in (f"t = {error.time:.6g} s", error.problem, f"{kept} kept rows") + words:
        assert word in message, (word, message)


@pytest.mark.parametrize("every", [1, 4])
@pytest.mark.parametrize("case", FAILING)
def test_the_partial_holds_the_bits_of_a_shorter_run_loads_and_torques_too(case, every, monkeypatch):
    params, picks, t_end, dt, _ = FAILING[case]
    for chunk in (simulation.CHUNK_STEPS, 5, 1):   # a refusal inside a chunk, at its first row, at its last
        monkeypatch.setattr(simulation, "CHUNK_STEPS", chunk)
        with pytest.raises(SimulationError) as caught:
            simulate(params, picks, t_end, dt, every=every)
        partial = caught.value.partial
        last = (round(caught.value.time / dt) - 1) // every * every    # the last kept step before the stop
        assert partial.t[-1] == last * dt
        if last == 0:
            assert partial.t.size == 1
            continue
        shorter = simulate(params, picks, last * dt, dt, every=every)
        for name in ("t", "q", "qd", "loads", "torques"):
            assert getattr(partial, name).tobytes() == getattr(shorter, name).tobytes(), (name, chunk)
        for n in range(partial.t.size):     # each row's outputs are the picks at its state (t < T: d(t - T) = d at rest)
            x = np.concatenate([partial.q[n], partial.qd[n]])
            expected = picks.evaluate(partial.t[n], _drums(params, x), _drums(params, np.zeros(10)))
            assert np.concatenate([partial.loads[n], partial.torques[n]]).tobytes() == expected.tobytes(), n
        assert list(partial.columns())[-4:] == ["M_drum1", "M_drum2", "tau_arm1", "tau_arm2"]


def test_a_passing_closed_loop_is_not_cut_by_the_check():
    """The lightly loaded guided machine of test_cutting_loop runs its two passes to the end."""
    picks = PickLoads.for_machine(GUIDED, cutting_resistance=1e3)
    result = simulate(GUIDED, picks, 2 * picks.pass_period, picks.pass_period / 300)
    assert result.t.size == 601


def test_the_closed_loop_mode_estimate_is_the_shearers_without_cutting_and_grows_with_it():
    rest = np.zeros(10)
    alone = simulation.fastest_mode(GUIDED, rest, np.zeros(4))
    free = closed_loop_fastest_mode(GUIDED, PickLoads.for_machine(GUIDED, cutting_resistance=0.0), rest)
    assert free == alone
    stiff = closed_loop_fastest_mode(GUIDED, PickLoads.for_machine(GUIDED, cutting_resistance=1e9), rest)
    assert stiff > 10 * alone


def test_an_initial_state_past_the_bounds_is_refused_before_the_closed_loop():
    with pytest.raises(ValueError, match="x0: initial body rotation theta"):
        simulate(GUIDED, PickLoads.for_machine(GUIDED), 0.01, 1e-3, x0=(0, 0, 0.8) + (0,) * 7)


@pytest.mark.parametrize("arm_torques", [True, False])
def test_the_closed_loop_mode_estimate_is_that_of_the_loops_own_right_hand_side(arm_torques):
    """The machine cutting the spec's coal, at a deflected state: against the eigenvalues of a central
    difference (1e-7) of the loop's right-hand side itself, x -> (qd, accelerations(q, qd, f, tau)) with
    f, tau = PickLoads.evaluate at the drums' displacements d(x), d(t - T) held at d(x0): the model's
    public functions, not the Jacobian. The torques' columns count: the two estimates differ."""
    picks = PickLoads.for_machine(MACHINE)
    x0 = np.array([2e-3, -1e-3, 1e-4, -4e-3, 3e-3, 0.0, 0.0, 0.0, 0.0, 0.0])

    def drums(x):
        values = observables(x[:5], x[5:], MACHINE)
        return [values[name] for name in DRUMS]

    held = drums(x0)

    def rhs(x):
        out = picks.evaluate(0.0, drums(x), held)
        tau = out[6:8] if arm_torques else (0.0, 0.0)
        return np.concatenate([x[5:], accelerations(x[:5], x[5:], out[:4], MACHINE, tau_arm=tau)])

    step, J = 1e-7, np.zeros((10, 10))
    for j in range(10):
        e = np.zeros(10)
        e[j] = step
        J[:, j] = (rhs(x0 + e) - rhs(x0 - e)) / (2 * step)
    expected = float(np.max(np.abs(np.linalg.eigvals(J))))
    estimate = closed_loop_fastest_mode(MACHINE, picks, x0, arm_torques)
    other = closed_loop_fastest_mode(MACHINE, picks, x0, not arm_torques)
    print(f"arm_torques={arm_torques}: estimate {estimate:.9g}, difference of the rhs {expected:.9g}, "
          f"the other {other:.9g} 1/s")
    assert estimate == pytest.approx(expected, rel=1e-7)
    assert abs(other - estimate) > 1e-4 * estimate
