"""Outputs an engineer reads (issue 29 item 4): --output-interval thins the written rows only,
and the CSVs carry their units in the trace reader's header form, reading back bit for bit."""
from __future__ import annotations

import numpy as np

from compare import same_bits
from test_cli_errors import assert_one_line, shearer

from shearer_core import ShearerParams, simulate
from shearer_core.loads import HarmonicLoads
from shearer_core.result_csv import read_columns
from shearer_core.trace_csv import read_trace


def _run(tmp_path, out, *extra):
    done = shearer(["run", "--t-end", "0.1", "--no-plot", "--out", out, *extra], tmp_path)
    assert done.returncode == 0, done.stderr
    return read_columns(tmp_path / out / "core_case.csv")


def test_output_interval_writes_the_full_runs_rows_at_its_times(tmp_path):
    full, thinned = _run(tmp_path, "full"), _run(tmp_path, "thin", "--output-interval", "0.01")
    assert list(thinned) == list(full) and thinned["time"].size == 11 and full["time"].size == 101
    for name in full:
        assert same_bits(thinned[name], full[name][::10]), name


def test_output_interval_not_a_whole_multiple_of_dt_is_one_line_naming_both(tmp_path):
    for interval in ("0.0015", "0", "-0.01"):
        done = shearer(["run", "--t-end", "0.1", "--no-plot", "--output-interval", interval], tmp_path)
        assert_one_line(done, (f"--output-interval {float(interval):g}", "--dt 0.001", "whole multiple"))
        assert not (tmp_path / "out" / "core_case.csv").exists()


def test_a_written_run_reads_back_bitwise_as_its_columns_and_as_a_trace(tmp_path):
    result = simulate(ShearerParams(), HarmonicLoads(), 0.05, 1e-3)
    path = tmp_path / "out" / "core" / "run.csv"   # a folder not there yet: to_csv makes it (README)
    result.to_csv(path)
    assert path.read_text().startswith('"time [s]","u [m]","w [m]","theta [rad]"')
    back = read_columns(path)
    assert list(back) == list(result.columns())
    for name, values in result.columns().items():
        assert same_bits(back[name], values), name
    trace = read_trace(path)   # the header's units, as the trace reader takes them
    assert same_bits(np.asarray(trace.time), result.t)
    assert same_bits(np.asarray(trace.loads), result.loads)


def test_demo_output_interval_thins_the_fmus_rows_its_step_stays_dt(coal_shearer_fmu, tmp_path):
    """Through fmpy: the thinned rows are the full run's (fmpy steps by --dt either way); and the
    demo says nothing the user need not read: no warning (fmpy's `missing input` included)."""
    runs = {}
    for out, extra in (("full", []), ("thin", ["--output-interval", "0.02"])):
        done = shearer(["demo", "--fmu", str(coal_shearer_fmu), "--t-end", "0.1", "--out", out, *extra], tmp_path)
        assert done.returncode == 0, done.stderr
        assert done.stderr == "" and "warning" not in done.stdout.lower(), done.stdout + done.stderr
        runs[out] = read_columns(tmp_path / out / "paper_case.csv")
    assert runs["thin"]["time"].size == 6 and runs["full"]["time"].size == 101
    for name in runs["full"]:
        assert same_bits(runs["thin"][name], runs["full"][name][::20]), name
