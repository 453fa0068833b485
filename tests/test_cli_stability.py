"""`shearer stability`: the JSON at the default drum speed is the study's boundary, the chart is
written with its units, and bad arguments are one line on stderr with a non-zero exit."""
import csv
import json

import pytest

from shearer_cli.cli import main
from shearer_core import ShearerParams
from shearer_studies import stability


def test_machine_json_is_the_studys_boundary_and_verdict(capsys):
    assert main(["stability", "--preset", "machine", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    machine = ShearerParams.machine()
    point = stability.critical_value(machine, stability.picks_for("machine", machine))
    assert result["param"] == "cutting_resistance" and result["critical"] == point.critical
    assert result["drum_speed"] == pytest.approx(3.141592653589793) and result["operating"] == 2e5
    assert result["ratio"] == 2e5 / point.critical and result["stable"] is bool(2e5 < point.critical) is False
    assert result["arm_torques"] is True


def test_no_arm_torques_is_the_specs_prototype(capsys):
    """cutting-spec.md's guided prototype without the reaction on the arms: 1.57e3 N/m."""
    assert main(["stability", "--preset", "guided", "--json", "--no-arm-torques"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["critical"] == pytest.approx(1.57e3, rel=5e-3) and result["arm_torques"] is False


def test_the_chart_is_written_with_units(tmp_path, capsys):
    out = tmp_path / "chart"
    assert main(["stability", "--preset", "guided", "--pick", "cutting_resistance=1000", "--speeds", "3,4,2",
                 "--out", str(out)]) == 0
    assert "below it: the cut is stable" in capsys.readouterr().out
    with open(out / "stability_chart.csv") as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == ["drum_speed_rad_s", "critical_N_per_m", "chatter_frequency_rad_s", "period_s"]
    assert [float(r[0]) for r in rows[1:]] == [3.0, 4.0] and all(float(r[1]) > 0 for r in rows[1:])
    assert (out / "stability_chart.png").stat().st_size > 1000


@pytest.mark.parametrize("argv, words, status", [
    (["--pick", "lines"], "--pick needs NAME=VALUE", 2),
    (["--pick", "lines=0"], "parameter lines = 0 must be >= 1", 2),
    (["--pick", "rpm=30"], "unknown parameter(s): rpm", 2),
    (["--speeds", "4,3,5", "--out", "x"], "--speeds needs LOW,HIGH,N", 2),
    (["--speeds", "3,4,5"], "--speeds and --out go together", 2),
    (["--preset", "guided", "--pick", "pick_law=evans"], "pick_law = 'evans'", 1),
])
def test_bad_arguments_are_one_line(argv, words, status, capsys):
    assert main(["stability", *argv]) == status
    err = capsys.readouterr().err
    assert err.startswith("shearer stability: ") and words in err and err.count("\n") == 1
