"""The regenerative boundary (shearer_studies.stability) against things it does not compute itself:
the pick-force and arm-torque gain against the cutting spec's closed form and a coarse finite difference
of the pick model, the boundary without the arm torques against the spec's recorded prototype figure,
and the semi-discretization of the time-periodic system (not averaged) against the D-subdivision."""
import numpy as np
import pytest

from shearer_core import ShearerParams
from shearer_core.cutting import PickLoads
from shearer_studies import stability

GUIDED = ShearerParams.guided()
MACHINE = ShearerParams.machine()


def test_the_leading_drums_gain_is_the_specs_closed_form():
    """Drum 1 leading fully in coal (the roof 1 m above it): over the front half, z picks spread evenly,
    F_c = A h, h = (d - d_delayed) . n, f = -sum F_c (t + k_n n), so
    H = -(z A / 4) (k_n I + sigma_1 [[0, -1], [1, 0]]); drum 1's loads do not depend on drum 2."""
    picks = PickLoads.for_machine(GUIDED, roof_clearance=1.0)
    H = stability.directional_matrix(picks, np.zeros(4))
    z, sigma, k_n = picks.vanes * picks.lines, picks.sense1, picks.normal_ratio
    closed = -(z * picks.cutting_resistance / 4) * (k_n * np.eye(2) + sigma * np.array([[0.0, -1.0], [1.0, 0.0]]))
    np.testing.assert_allclose(H[:2, :2], closed, rtol=0, atol=2e-3 * np.abs(closed).max())
    assert np.all(H[:2, 2:] == 0) and np.all(H[2:4, :2] == 0)


def test_the_leading_drums_torque_gain_is_the_specs_closed_form():
    """The same drum: M_1 = r_1 sum F_c = r_1 A sum (d - d_delayed) . n over the front half, and the
    mean of n over it is e_h / pi per pick, so dM_1/d(d_1 - d_1,delayed) = r_1 z A e_h / pi and
    tau_1 = -sigma_1 M_1 (the spec's reaction on the arm): d tau_1 = -sigma_1 r_1 z A e_h / pi
    (e_h = (-1, 0), drum 1 leading); tau_1 does not depend on drum 2, nor tau_2 on drum 1."""
    picks = PickLoads.for_machine(GUIDED, roof_clearance=1.0)
    H = stability.directional_matrix(picks, np.zeros(4))
    tau1, tau2 = stability.GAIN_OUTPUTS.index("tau_arm1"), stability.GAIN_OUTPUTS.index("tau_arm2")
    z = picks.vanes * picks.lines
    closed = -picks.sense1 * picks.r_drum1 * z * picks.cutting_resistance / np.pi * np.array([-1.0, 0.0])
    np.testing.assert_allclose(H[tau1, :2], closed, rtol=0, atol=2e-3 * np.abs(closed).max())
    assert np.all(H[tau1, 2:] == 0) and np.all(H[tau2, :2] == 0) and np.abs(H[tau2, 2:]).max() > 0


@pytest.mark.parametrize("d", [np.zeros(4), np.array([-3.9e-3, -7.1e-3, 1.2e-3, 13.2e-3])])
def test_the_gain_is_a_finite_difference_of_the_pass_averaged_loads(d):
    """Both drums (the trailing one under its cap), at rest and at the machine's loaded deflections:
    H against a 10 um central difference of the mean loads and arm torques (PickLoads' outputs f1..f4,
    tau_arm1, tau_arm2) over 360 times a pass (at d_delayed = d -+ e_j).
    (At 1 mm the thin chips at the front half's edges change sign: the gain is 0.7 % lower, the start of
    the picks leaving the cut.)"""
    picks = stability.picks_for("machine", MACHINE)
    H = stability.directional_matrix(picks, d)
    times, args, step = stability.pass_times(picks, 360), picks.kernel_arguments(), 1e-5
    rows = [0, 1, 2, 3, 6, 7]                 # f1..f4, tau_arm1, tau_arm2 of PickLoads' outputs
    coarse = np.zeros((6, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = step
        coarse[:, j] = np.mean([picks.evaluate(t, d, d - e, args)[rows] - picks.evaluate(t, d, d + e, args)[rows]
                                for t in times], axis=0) / (2 * step)
    for block in (slice(0, 4), slice(4, 6)):  # the loads (N/m) and the torques (N m/m), each to its own size
        np.testing.assert_allclose(H[block], coarse[block], rtol=0, atol=5e-3 * np.abs(H[block]).max())
    assert np.abs(H[2:4, 2:]).max() > 0.1 * np.abs(H[:2, :2]).max()     # the trailing drum cuts
    assert np.abs(H[5, 2:]).max() > 0.1 * np.abs(H[4, :2]).max()       # and its torque answers


def test_the_leading_drums_gain_in_d_is_minus_its_gain_in_the_delayed_d():
    """The linear system takes d(f, tau)/dd = -d(f, tau)/dd(t - T) = H (regeneration). For the leading
    drum fully in coal no pick crosses a cap or the seam's edge as the drum moves, so central differences
    in d at d(t - T) held and in d(t - T) at d held, averaged over the pass as directional_matrix is,
    are H and -H, loads and torques."""
    picks = PickLoads.for_machine(GUIDED, roof_clearance=1.0)
    H = stability.directional_matrix(picks, np.zeros(4))
    times, args, step = stability.pass_times(picks, 97), picks.kernel_arguments(), 1e-7
    rows, d = [0, 1, 6], np.zeros(4)              # drum 1's f1, f2 and tau_arm1
    now, delayed = np.zeros((3, 2)), np.zeros((3, 2))
    for j in range(2):
        e = np.zeros(4)
        e[j] = step
        now[:, j] = np.mean([picks.evaluate(t, d + e, d, args)[rows] - picks.evaluate(t, d - e, d, args)[rows]
                             for t in times], axis=0) / (2 * step)
        delayed[:, j] = np.mean([picks.evaluate(t, d, d + e, args)[rows] - picks.evaluate(t, d, d - e, args)[rows]
                                 for t in times], axis=0) / (2 * step)
    tolerance = 1e-6 * np.abs(H[:2, :2]).max()
    np.testing.assert_allclose(now, -delayed, rtol=0, atol=tolerance)
    np.testing.assert_allclose(now, H[[0, 1, 4], :2], rtol=0, atol=tolerance)


@pytest.fixture(scope="module")
def guided_verdict():
    return stability.verdict(GUIDED, PickLoads.for_machine(GUIDED, cutting_resistance=1000.0))


@pytest.fixture(scope="module")
def guided_prototype():
    """The spec's prototype: the drives' reaction left out."""
    return stability.verdict(GUIDED, PickLoads.for_machine(GUIDED, cutting_resistance=1000.0), arm_torques=False)


def test_the_guided_boundary_without_the_arm_torques_is_the_specs_prototype_figure(guided_prototype):
    """cutting-spec.md: on the guided preset, no reaction torque on the arms, the averaged coefficients
    give 1.57e3 N/m, chatter 33.9 rad/s."""
    assert guided_prototype["critical"] == pytest.approx(1.57e3, rel=5e-3)
    assert guided_prototype["chatter_frequency"] == pytest.approx(33.9, abs=0.1)
    assert guided_prototype["period"] == pytest.approx(2 / 3)
    assert guided_prototype["arm_torques"] is False


def test_the_verdict_compares_the_operating_value(guided_verdict):
    assert guided_verdict["param"] == "cutting_resistance" and guided_verdict["stable"] is True
    assert guided_verdict["ratio"] == pytest.approx(1000.0 / guided_verdict["critical"], rel=1e-12)
    assert guided_verdict["arm_torques"] is True


def test_the_equilibrium_holds_the_mean_arm_torques():
    """The machine's loaded equilibrium with the torques: the kernel's accelerations vanish under the
    mean loads and torques, the torques are those of PickLoads' pass mean at its drums (the spec's
    -sigma_i M_i, not 0), and without them the rockers sit elsewhere."""
    from shearer_core.model import accelerations
    picks = stability.picks_for("machine", MACHINE)
    q, f, tau = stability.loaded_equilibrium(MACHINE, picks)
    assert np.max(np.abs(accelerations(q, np.zeros(5), f, MACHINE, tau_arm=tau))) < 1e-9
    mean = stability.pass_loads(picks, stability.drum_displacements(MACHINE, q))[:, 6:8].mean(axis=0)
    np.testing.assert_allclose(tau, mean, rtol=3e-3)
    assert np.all(np.abs(tau) > 1e4)
    q_idle, _, tau_idle = stability.loaded_equilibrium(MACHINE, picks, arm_torques=False)
    assert np.all(tau_idle == 0) and np.max(np.abs(q_idle[3:] - q[3:])) > 1e-3


def test_the_time_periodic_semi_discretization_brackets_the_averaged_boundary(guided_verdict):
    """The pick-by-pick H(t) at 72 steps per pass, not averaged, the arm torques acting: stable 1 %
    below the D-subdivision's critical value, unstable 1 % above it."""
    picks = PickLoads.for_machine(GUIDED)
    critical = guided_verdict["critical"]
    assert stability.periodic_radius(GUIDED, picks.replace(cutting_resistance=0.99 * critical), 72) < 1.0
    assert stability.periodic_radius(GUIDED, picks.replace(cutting_resistance=1.01 * critical), 72) > 1.0


def test_the_evans_law_is_refused_by_name():
    with pytest.raises(ValueError, match="pick_law = 'evans'"):
        stability.critical_value(GUIDED, PickLoads.for_machine(GUIDED, pick_law="evans"))


def test_twenty_times_every_mass_stiffness_and_damping_is_twenty_times_the_boundary(guided_prototype):
    """The linear delayed system is homogeneous in them (A unchanged, B / 20, the loaded deflections the
    same at 20x the loads): without the arm torques the spec's prototype, 3.15e4 N/m."""
    fields = ["m1", "m2", "rho"] + [f"{kind}{i}" for kind in "kc" for i in range(1, 7)]
    heavy = GUIDED.replace(**{name: 20 * getattr(GUIDED, name) for name in fields})
    point = stability.critical_value(heavy, PickLoads.for_machine(heavy), arm_torques=False)
    assert point.critical == pytest.approx(20 * guided_prototype["critical"], rel=1e-6)
    assert point.critical == pytest.approx(3.15e4, rel=5e-3)
