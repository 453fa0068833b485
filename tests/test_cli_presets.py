"""--preset and --param on every `shearer` command that takes model parameters."""
import re
from pathlib import Path

import numpy as np
import pytest

from compare import peak_relative_error, same_bits
from shearer_cli.cli import build_parser, main
from shearer_cli.commands import parameters
from shearer_core import HarmonicLoads, ShearerParams, simulate
from shearer_core.params import PRESETS
from shearer_core.result_csv import read_columns

COMMANDS = {"run": ["run"], "paper": ["paper"], "modes": ["modes"], "sweep": ["sweep", "x.toml", "--out", "o"]}


ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("command", COMMANDS)
def test_preset_then_param_gives_the_parameters(command, preset):
    parser = build_parser()
    args = parser.parse_args(COMMANDS[command] + ["--preset", preset, "--param", "k5=3e7", "--param", "c3=900"])
    assert parameters.params_from(args) == ShearerParams.preset(preset, k5=3e7, c3=900.0)
    args = parser.parse_args(COMMANDS[command] + ["--param", "k5=2e6"])
    # sweep's default is the spec's preset; the others default to the paper's model
    assert parameters.params_from(args, "paper" if command == "sweep" else None) == ShearerParams(k5=2e6)


def test_every_command_with_a_preset_offers_every_preset_and_its_help_names_each():
    """The commands found by parsing, not by a list: each that has --preset takes all of PRESETS."""
    parser = build_parser()
    subcommands = next(a for a in parser._actions if a.dest == "command").choices
    with_preset = {}
    for name, sub in subcommands.items():
        for action in sub._actions:
            if "--preset" in action.option_strings:
                with_preset[name] = action
    assert set(with_preset) >= set(COMMANDS)
    for name, action in with_preset.items():
        assert tuple(action.choices) == tuple(PRESETS), name
        for preset in PRESETS:
            assert re.search(rf"\b{preset} \(", action.help), (name, preset)


def test_the_docs_list_every_preset_where_they_list_the_choices():
    """README and docs/: each `--preset a|b|...` names all of PRESETS."""
    found = 0
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for listed in re.findall(r"--preset ((?:\w+\|)+\w+)", path.read_text(encoding="utf-8")):
            assert listed.split("|") == list(PRESETS), (path.name, listed)
            found += 1
    assert found >= 2


@pytest.mark.parametrize("setting, word", [("k5", "NAME=VALUE"), ("k5=lots", "'k5=lots'"), ("k7=1", "k7"),
                                           ("k5=-1", "k5")])
def test_a_bad_param_is_refused_naming_it(setting, word, capsys, tmp_path):
    assert main(["run", "--param", setting, "--out", str(tmp_path), "--no-plot"]) == 2
    assert word in capsys.readouterr().err


def test_an_unknown_preset_is_refused_by_the_parser(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["modes", "--preset", "held"])
    assert "held" in capsys.readouterr().err


def test_run_with_the_guided_preset_writes_its_own_files(tmp_path):
    """The guided run's CSV holds the guided model's run (bit for bit: result_csv's 17 digits), not the paper's."""
    assert main(["run", "--preset", "guided", "--t-end", "0.5", "--no-plot", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "core_case_guided.csv").is_file() and not (tmp_path / "core_case.csv").exists()
    table = read_columns(tmp_path / "core_case_guided.csv")
    guided = simulate(ShearerParams.guided(), HarmonicLoads(), 0.5, 1e-3).columns()
    paper = simulate(ShearerParams(), HarmonicLoads(), 0.5, 1e-3).columns()
    assert list(table) == list(guided)          # every column, in order
    for name in guided:
        assert same_bits(table[name], guided[name]), name
    for name in ("u", "w", "theta", "phi1", "phi2"):
        assert peak_relative_error(table[name], paper[name], name) > 1e-2     # the preset took effect
    assert not np.any(paper["F_trac1"]) and np.max(np.abs(table["F_trac1"])) > 1.0   # the traction is guided's


def test_run_cutting_picks_runs_the_closed_loop_in_the_core(tmp_path):
    """`run --preset machine --cutting picks`: the core's closed loop on the machine and its drums (the CSV
    to its 12 printed digits, torques included), whose leading drum at rest starts on the cutting spec's
    closed-form mean (48, -80) kN (36 picks: a ripple under 1 %), not the paper's 800 N."""
    from shearer_core.cutting import PickLoads
    from shearer_core.params import MACHINE_DRUM
    assert main(["run", "--preset", "machine", "--cutting", "picks", "--pick", "haulage_speed=0.05",
                 "--t-end", "0.2", "--no-plot", "--out", str(tmp_path)]) == 0
    table = read_columns(tmp_path / "core_case_machine_picks.csv")
    machine = ShearerParams.machine()
    picks = PickLoads.for_machine(machine, **{**MACHINE_DRUM, "haulage_speed": 0.05})
    expected = simulate(machine, picks, 0.2, 1e-3).columns()
    assert list(table) == list(expected)
    for name in ("u", "phi1", "phi2", "f1", "f4", "M_drum1", "M_drum2", "tau_arm1", "tau_arm2"):
        assert peak_relative_error(table[name], expected[name], name) < 1e-11
    closed_form = 36 * 2e5 * (0.05 * 2 / 3) / 4       # z A f_z / 4, f_z = v_h T
    assert (table["f1"][0], table["f2"][0]) == pytest.approx((0.6 * closed_form, -closed_form), rel=0.01)


def test_run_fmu_hands_the_fmu_the_input_tables_derivatives(coal_shearer_fmu, tmp_path, capsys):
    """`shearer run --fmu`: the FMU with the table and its slopes (shearer_host.run's
    input_derivatives), which differs from --hold-inputs (fmpy's held run) by the loads' hold."""
    from shearer_host.run import simulate_fmu
    common = ["--preset", "guided", "--t-end", "0.2", "--no-plot", "--fmu", str(coal_shearer_fmu)]
    assert main(["run", *common, "--out", str(tmp_path / "rates")]) == 0
    assert main(["run", *common, "--hold-inputs", "--out", str(tmp_path / "held")]) == 0
    runs = {kind: read_columns(tmp_path / kind / "fmu_case_guided.csv")
            for kind in ("rates", "held")}
    for kind, derivatives in (("rates", True), ("held", False)):
        expected = simulate_fmu(ShearerParams.guided(), HarmonicLoads(), 0.2, 1e-3, fmu=coal_shearer_fmu,
                                input_derivatives=derivatives)
        for name in ("u", "theta", "phi1"):
            assert peak_relative_error(runs[kind][name], expected[name], name) < 1e-12, (kind, name)
    assert peak_relative_error(runs["rates"]["theta"], runs["held"]["theta"], "theta") > 1e-4
    assert "input table with its derivatives" in capsys.readouterr().out
    assert main(["run", "--hold-inputs", "--out", str(tmp_path), "--no-plot"]) == 2
    assert "--hold-inputs needs --fmu" in capsys.readouterr().err


@pytest.mark.parametrize("fixture", ["coal_shearer_fmu", "native_fmi3_fmu"])
def test_run_fmu_takes_the_fmus_own_parameters(fixture, request, tmp_path, capsys):
    """`run --fmu --param` takes every parameter of the FMU's modelDescription (pythonfmu FMI 2.0,
    native FMI 3.0). rk4_max_step = dt/4 under constant loads (a constant trace: held or
    interpolated alike) gives the core's run at dt/4, every 4th row, to round-off (measured
    1.0e-15 relative: the FMU's substeps and times are its own sums), where the default (one
    substep a step) is 4e-8 to 3e-6 away; u0 is the first row's u; an unknown name is refused
    in one line naming it, and the core's `run` says rk4_max_step is the FMU's."""
    fmu = request.getfixturevalue(fixture)
    trace = tmp_path / "constant.csv"
    trace.write_text("time,f1,f2,f3,f4\n0,800,700,800,700\n0.2,800,700,800,700\n")
    common = ["--preset", "guided", "--t-end", "0.2", "--no-plot", "--input-file", str(trace)]
    assert main(["run", *common, "--dt", "2.5e-4", "--out", str(tmp_path / "core")]) == 0
    assert main(["run", *common, "--fmu", str(fmu), "--param", "rk4_max_step=2.5e-4",
                 "--out", str(tmp_path / "quarter")]) == 0
    assert main(["run", *common, "--fmu", str(fmu), "--out", str(tmp_path / "default")]) == 0
    core = read_columns(tmp_path / "core" / "core_case_guided.csv")
    quarter = read_columns(tmp_path / "quarter" / "fmu_case_guided.csv")
    default = read_columns(tmp_path / "default" / "fmu_case_guided.csv")
    assert quarter["time"].size == 201
    for name in ("u", "w", "theta", "phi1", "phi2"):
        assert peak_relative_error(quarter[name], core[name][::4], name) < 1e-13
        assert peak_relative_error(default[name], core[name][::4], name) > 1e-8

    assert main(["run", *common, "--fmu", str(fmu), "--param", "u0=0.0125", "--param", "c3=950",
                 "--t-end", "0.01", "--out", str(tmp_path / "u0")]) == 0
    assert read_columns(tmp_path / "u0" / "fmu_case_guided.csv")["u"][0] == 0.0125
    capsys.readouterr()
    assert main(["run", *common, "--fmu", str(fmu), "--param", "nope=1", "--param", "k3=2e6",
                 "--param", "zz=2", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--param nope, zz:" in err and "rk4_max_step" in err, err
    assert main(["run", *common, "--fmu", str(fmu), "--param", "rk4_max_step=-1", "--out", str(tmp_path / "x")]) == 1
    err = capsys.readouterr().err   # the FMU's own check of the value, named; not a --dt hint
    assert err.count("\n") == 1 and "start values" in err and "rk4_max_step" in err and "--dt" not in err, err
    assert main(["run", *common, "--param", "rk4_max_step=2.5e-4", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "rk4_max_step: the FMU's own, which `run --fmu` takes" in err, err
