"""`shearer stability` against the time domain: the closed cutting loop (shearer_core's simulate with
PickLoads, pick by pick at every RK4 stage, the delay from the run's history, the drives' reaction
torques acting on the arms) on the guided preset, from rest, at 0.8 and 1.25 times the critical
cutting_resistance. The drum's vibration envelope decays below the boundary and grows above it, at the
rate of the linear delayed system's rightmost root (the semi-discretization's ln|mu| / T). The same
without the torques, against the boundary without them (5.2 times lower: the 0.8 run with the
torques cuts a coal that, without them, would chatter)."""
import pytest

from shearer_core import ShearerParams
from shearer_core.cutting import PickLoads
from shearer_studies import stability, stability_time

GUIDED = ShearerParams.guided()
PICKS = PickLoads.for_machine(GUIDED)


@pytest.fixture(scope="module")
def critical():
    return {arm: stability.critical_value(GUIDED, PICKS, arm_torques=arm).critical for arm in (True, False)}


def test_the_arm_torques_move_the_boundary(critical):
    """With the reaction acting the boundary is 8.2e3 N/m, without it the spec's 1.57e3: the 0.8 run
    below is past the boundary without the torques."""
    assert 0.8 * critical[True] > 1.25 * critical[False]


@pytest.mark.parametrize("arm_torques", [True, False])
@pytest.mark.parametrize("ratio", [0.8, 1.25])
def test_the_drum_vibration_decays_below_the_boundary_and_grows_above_it(critical, ratio, arm_torques):
    value = critical[arm_torques]
    run = stability_time.cut_run(GUIDED, PICKS, value, ratio, t_end=10.0, arm_torques=arm_torques)
    assert run.stopped_at is None
    linear = stability.linear_growth_rate(GUIDED, PICKS.replace(cutting_resistance=ratio * value),
                                          arm_torques=arm_torques)
    print(f"arm_torques={arm_torques}, {ratio} x {value:.6g} N/m: growth {run.growth_rate:.4g} 1/s, "
          f"linear {linear:.4g} 1/s")
    assert (run.growth_rate > 0) == (ratio > 1) == (linear > 0)
    assert run.growth_rate == pytest.approx(linear, rel=0.2)
    assert abs(run.growth_rate) > 0.03       # a clear decay or growth: e^(0.03 x 7 s) = 1.23


def test_a_run_that_grows_past_the_bounds_is_read_from_its_kept_rows(critical):
    """3 times past the boundary, the torques acting, the vibration grows until walking unit 1 leaves
    the model's bounds at 7.671 s: the SimulationError's .partial rows are the run, and their envelope
    grows (slower than the linear 0.94 1/s: picks leave the cut at large amplitude)."""
    run = stability_time.cut_run(GUIDED, PICKS, critical[True], 3.0, t_end=10.0)
    assert run.stopped_at == pytest.approx(7.671)
    assert run.t[-1] == pytest.approx(7.670) and "walking unit 1" in run.message
    assert len(run.window_times) == 7 and run.growth_rate > 0.3
