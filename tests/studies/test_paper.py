"""The paper command and its runner: outputs, engine contract, the studies as data."""
import csv
import math
import sys

import numpy as np
import pytest

from figure_tools import assert_plotted
from shearer_core import HarmonicLoads, ShearerParams
from shearer_cli.cli import main
from shearer_cli.commands.paper import METRIC_HEADER
from shearer_studies.studies import core_engine, paper_setup, run_cases, truncate

FIGURES = [f"fig{n:02d}.png" for n in range(6, 17)]
CASES = {"base", "alpha2_45", "k34_2.5e6", "c34_950"}
COORDS = {"u", "w", "theta", "phi1", "phi2"}


@pytest.fixture(scope="module")
def short_paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    code = main(["paper", "--engine", "core", "--t-end", "3", "--dt", "2e-3", "--out", str(out)])
    return code, out


def test_paper_command_writes_every_figure_and_report(short_paper_run):
    code, out = short_paper_run
    assert code == 0
    for name in ["metrics.csv", "metrics.md", "comparison.md", "sensitivity.md"]:
        assert (out / name).read_text().strip(), name
    # Fig. 6 and the response spectra: a panel per coordinate; load spectra: f1..f4
    axes = dict.fromkeys(FIGURES + ["sensitivity.png"], 1) | {"fig06.png": 5, "spectra.png": 5,
                                                              "load_spectrum.png": 4}
    for name, n_axes in axes.items():
        assert_plotted(out / name, n_axes)


def test_metrics_csv_has_the_columns_and_one_row_per_case_and_coordinate(short_paper_run):
    _, out = short_paper_run
    with open(out / "metrics.csv", newline="") as stream:
        rows = list(csv.reader(stream))
    assert tuple(rows[0]) == METRIC_HEADER == ("case", "coordinate", "max_abs", "ss_center",
                                               "ss_amplitude", "settling_time_s", "dominant_freq_rad_s")
    body = rows[1:]
    assert {(r[0], r[1]) for r in body} == {(c, q) for c in CASES for q in COORDS}
    assert len(body) == len(CASES) * len(COORDS)
    for row in body:
        for index, cell in enumerate(row[2:], start=2):
            if cell == "":
                assert METRIC_HEADER[index] == "settling_time_s"   # only "not settled" may be empty
            else:
                assert math.isfinite(float(cell))


def test_metrics_markdown_says_not_settled_exactly_where_the_csv_is_empty(short_paper_run):
    _, out = short_paper_run
    with open(out / "metrics.csv", newline="") as stream:
        empty = {(r[0], r[1]) for r in list(csv.reader(stream))[1:] if r[5] == ""}
    table = [line.strip("|").split("|") for line in (out / "metrics.md").read_text().splitlines()
             if line.startswith("| ") and not line.startswith("| case")]
    marked = {(c[0].strip(), c[1].strip()) for c in table if c[5].strip() == "not settled"}
    assert marked == empty


def test_fmu_engine_missing_gives_a_clear_message_and_exit_code(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "shearer_host.run", None)   # makes the import fail
    code = main(["paper", "--engine", "fmu", "--t-end", "1", "--dt", "1e-2", "--out", str(tmp_path)])
    assert code == 2
    assert "--engine core" in capsys.readouterr().err


def test_runner_runs_each_parameter_set_once_to_its_longest_duration():
    calls = []

    def engine(params, loads, t_end, dt):
        calls.append((params, t_end, dt))
        return core_engine(params, loads, t_end, dt)

    cases, _, _, _ = paper_setup(t_end=0.2)
    runs = run_cases(list(cases.values()), engine, 1e-2)
    assert set(runs) == set(cases)
    # base (0.2 s), base_60s (0.4 s) share one run; base_dt_half runs at half the step
    assert len(calls) == len(cases) - 1
    assert (ShearerParams(), 0.4, 1e-2) in calls and (ShearerParams(), 0.4, 5e-3) in calls
    for name, case in cases.items():
        assert runs[name]["time"][-1] == pytest.approx(case.t_end)


def test_a_shorter_case_is_exactly_the_prefix_of_a_longer_run():
    params, loads = ShearerParams(), HarmonicLoads()
    short, long = core_engine(params, loads, 0.5, 1e-3), core_engine(params, loads, 1.0, 1e-3)
    prefix = truncate(long, 0.5)
    assert list(prefix) == list(short)
    for name in short:
        np.testing.assert_array_equal(prefix[name], short[name])


def test_studies_are_the_papers_cases():
    cases, studies, metric_cases, _ = paper_setup()
    base = ShearerParams()
    assert cases["base"].t_end == 30.0 and cases["base"].params == base
    assert cases["base"].loads == HarmonicLoads()
    assert cases["alpha2_45"].params == base.replace(alpha2=math.radians(45.0))
    assert cases["k34_2.5e6"].params == base.replace(k3=2.5e6, k4=2.5e6)
    assert cases["c34_950"].params == base.replace(c3=950.0, c4=950.0)
    assert cases["c34_950"].t_end == 60.0 and cases["base_60s"].t_end == 60.0
    assert set(metric_cases) == CASES
    assert [n for s in studies for n, _ in s.figures] == list(range(8, 17))
