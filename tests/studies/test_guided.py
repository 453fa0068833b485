"""The guided preset (the machine held on its track by the traction element) is a well-posed
model: one admissible upright equilibrium, stable (with gravity too), runs that converge in the
step, settle, and sweeps whose table does not depend on the step. The paper's model has none of
these; the tests that say so keep the contrast in the suite (docs/validation.md)."""
import math

import numpy as np
import pytest

from shearer_core import HarmonicLoads, ShearerParams
from shearer_core.model import COORDINATES, observables
from shearer_core.params import GUIDED_TRACTION
from shearer_core.simulation import simulate
from shearer_studies.analysis import find_equilibria, linearize
from shearer_studies.metrics import METRIC_COLUMNS, response_metrics
from shearer_studies.sweep import sweep, table_columns

PAPER, GUIDED = ShearerParams(), ShearerParams.guided()
LOADS = HarmonicLoads()
MEAN = LOADS.F0                      # the paper's static loads F_i0 = 800 N
T_END, DT = 30.0, 1e-3               # the paper's Figure 6 run
SWEEP = [{"k3": k, "k4": k, "c3": c, "c4": c} for k in (1.5e6, 2.5e6) for c in (900.0, 1100.0)]


def test_guided_is_the_paper_case_plus_the_specs_traction_values():
    assert GUIDED == PAPER.replace(k5=1e8, k6=1e8, c5=2e5, c6=2e5)   # model-spec.md, "Traction element"
    assert GUIDED_TRACTION == {"k5": 1e8, "k6": 1e8, "c5": 2e5, "c6": 2e5}
    assert ShearerParams.preset("paper") == PAPER and ShearerParams.preset("guided", k5=3e7).k5 == 3e7
    with pytest.raises(ValueError, match="unknown preset 'held'"):
        ShearerParams.preset("held")


def _admissible(report):
    return [i for i, ok in enumerate(report.admissible) if ok]


@pytest.mark.parametrize("g", [0.0, 9.81])
def test_guided_has_one_admissible_equilibrium_upright_and_strictly_stable(g):
    params = GUIDED.replace(g=g)
    report = find_equilibria(params, MEAN)
    (i,) = _admissible(report)        # exactly one; any other root has a unit past the horizontal
    q = report.solutions[i]
    assert report.isolated[i] and report.upright[i]
    assert np.max(np.abs(np.degrees(report.tilts[i]))) < 0.1
    eigenvalues = np.linalg.eigvals(linearize(params, q, MEAN).A)
    assert np.max(eigenvalues.real) < -0.1      # every mode decays, none is a neutral mechanism
    # statics, independently of the root finder: with the units upright, the two traction
    # springs carry the horizontal load f1 + f3 = 1600 N (the units only a small share)
    forces = observables(q, np.zeros(5), params)
    assert forces["F_trac1"] + forces["F_trac2"] == pytest.approx(MEAN[0] + MEAN[2], rel=0.02)


def test_paper_model_hangs_tilted_without_gravity_and_is_unstable_upright_with_it():
    report = find_equilibria(PAPER, MEAN)
    (i,) = _admissible(report)
    assert np.min(np.abs(np.degrees(report.tilts[i]))) > 40.0      # units tilted about 45 deg
    assert not any(report.upright)
    heavy = find_equilibria(PAPER.replace(g=9.81), MEAN)
    upright = [j for j in _admissible(heavy) if heavy.upright[j]]
    assert upright and not any(heavy.stable[j] for j in upright)   # an inverted pendulum
    assert not any(heavy.stable[j] for j in _admissible(heavy))


@pytest.fixture(scope="module")
def runs():
    """(preset, dt) -> columns of the paper's 30 s case."""
    return {(name, dt): simulate(params, LOADS, T_END, dt).columns()
            for name, params in (("paper", PAPER), ("guided", GUIDED)) for dt in (DT, DT / 2)}


def _parting(runs, name):
    """Per coordinate: |x(1 ms) - x(0.5 ms)| / range of x, at every 1 ms time."""
    a, b = runs[name, DT], runs[name, DT / 2]
    np.testing.assert_allclose(a["time"], b["time"][::2], rtol=0, atol=1e-12)
    return a["time"], {c: np.abs(a[c] - b[c][::2]) / np.ptp(a[c]) for c in COORDINATES}


def test_guided_runs_at_1ms_and_half_agree_to_1e4_of_each_range(runs):
    _, parting = _parting(runs, "guided")
    for name, d in parting.items():
        assert d.max() < 1e-4, name


def test_paper_model_runs_at_1ms_and_half_part_after_16s(runs):
    t, parting = _parting(runs, "paper")
    for name, d in parting.items():
        assert d[t >= 16.0].max() > 1e-2, name


def test_guided_response_settles_within_20s_into_the_excitation(runs):
    columns = runs["guided", DT]
    for name in COORDINATES:
        m = response_metrics(columns["time"], columns[name])
        assert m.settling_time_s is not None and m.settling_time_s < 20.0, name
        assert m.dominant_freq_rad_s == pytest.approx(LOADS.omega[0], rel=1e-3), name


def test_paper_model_does_not_settle_within_20s(runs):
    for dt in (DT, DT / 2):
        columns = runs["paper", dt]
        settled = [response_metrics(columns["time"], columns[n]).settling_time_s for n in COORDINATES]
        assert all(s is None or s >= 20.0 for s in settled), (dt, settled)


@pytest.fixture(scope="module")
def tables():
    """(preset, dt) -> the same 2 x 2 k3 x c3 sweep's table columns."""
    return {(name, dt): table_columns(sweep(params, SWEEP, LOADS, T_END, dt).table)
            for name, params in (("paper", PAPER), ("guided", GUIDED)) for dt in (DT, DT / 2)}


def test_guided_sweep_table_does_not_depend_on_the_step(tables):
    a, b = tables["guided", DT], tables["guided", DT / 2]
    assert list(a["coordinate"]) == list(b["coordinate"])
    for metric in METRIC_COLUMNS:
        assert not np.isnan(a[metric]).any() and not np.isnan(b[metric]).any(), metric   # all settled
        difference = np.abs(a[metric] - b[metric])
        if metric == "settling_time_s":   # a sampled instant: known to the finer run's step at best
            difference = np.maximum(difference - DT / 2, 0.0)
        assert np.max(difference / np.abs(a[metric])) < 1e-4, metric


def test_paper_model_sweep_table_changes_with_the_step(tables):
    a, b = tables["paper", DT], tables["paper", DT / 2]
    assert np.isnan(a["settling_time_s"]).all() and np.isnan(b["settling_time_s"]).all()
    worst = np.max(np.abs(a["ss_amplitude"] - b["ss_amplitude"]) / np.abs(a["ss_amplitude"]))
    assert worst > 0.1
