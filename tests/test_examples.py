"""The shipped recorded-trace example works through fmpy's CLI and its Python API."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
from fmpy.util import read_csv

from figure_tools import coloured_fraction
from fmu_tools import held_input_reference
from shearer_core import ShearerParams, TraceLoads

ROOT = Path(__file__).resolve().parent.parent
TRACE = ROOT / "examples" / "traces" / "cutting_load_trace.csv"
FMPY = Path(sys.executable).with_name("fmpy")
STOP = 1.0


def test_committed_trace_is_what_its_generator_makes():
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        from make_trace import make_trace
    finally:
        sys.path.pop(0)
    t, loads = make_trace()
    trace = TraceLoads.from_csv(TRACE)
    assert np.allclose(trace.time, t, rtol=0, atol=1e-9)
    assert np.allclose(trace.loads, loads, rtol=1e-9, atol=1e-6)
    # it has the advertised content: static level and the 6 and 48 rad/s lines
    spectrum = np.abs(np.fft.rfft(loads[:, 0] - loads[:, 0].mean())) / t.size * 2
    omega = 2 * np.pi * np.fft.rfftfreq(t.size, t[1] - t[0])
    assert abs(loads[:, 0].mean() - 800) < 20
    for line, amplitude in ((6.0, 400.0), (48.0, 120.0)):
        near = np.abs(omega - line) < 0.5
        assert 0.6 * amplitude < spectrum[near].max() < 1.3 * amplitude


LOGGER = ROOT / "examples" / "traces" / "logger_trace.csv"
LOGGER_COLUMNS = {"time": "Zeit", "f1": "Fx_left", "f2": "Fy_left", "f3": "Fx_right", "f4": "Fy_right"}


def test_the_logger_example_is_the_committed_trace_each_second_as_a_logger_writes_it():
    """examples/traces/logger_trace.csv (docs/cosimulation.md's `shearer trace normalize` example):
    its own names, `;` and decimal commas, ms and kN, CRLF; read, every row is the committed
    trace's row of that second, the same floats (the units shift the decimal text)."""
    raw = LOGGER.read_bytes()
    assert raw.startswith(b"Zeit;Fx_left") and b"\r\nms;kN;kN;kN;kN\r\n" in raw and b"0,8;" in raw
    logger, plain = TraceLoads.from_csv(LOGGER, columns=LOGGER_COLUMNS), TraceLoads.from_csv(TRACE)
    assert np.asarray(logger.time).size == 31
    assert np.asarray(logger.time).tobytes() == np.asarray(plain.time)[::100].tobytes()
    assert np.asarray(logger.loads).tobytes() == np.asarray(plain.loads)[::100].tobytes()


def test_make_trace_writes_exactly_the_committed_file(tmp_path):
    out = tmp_path / "trace.csv"
    subprocess.run([sys.executable, str(ROOT / "examples" / "make_trace.py"), "--out", str(out)],
                   check=True, capture_output=True, timeout=300)
    assert out.read_bytes() == TRACE.read_bytes()


def test_trace_runs_through_fmpy_cli_and_python_example_alike(coal_shearer_fmu, tmp_path):
    cli_out = tmp_path / "cli.csv"
    subprocess.run([str(FMPY), "simulate", str(coal_shearer_fmu), "--input-file", str(TRACE),
                    "--output-interval", "0.001", "--stop-time", str(STOP),
                    "--output-file", str(cli_out)], check=True, capture_output=True, timeout=300)
    subprocess.run([sys.executable, str(ROOT / "examples" / "run_recorded_trace.py"),
                    "--fmu", str(coal_shearer_fmu), "--stop-time", str(STOP), "--out", str(tmp_path)],
                   check=True, capture_output=True, timeout=300)
    cli, example = read_csv(str(cli_out)), read_csv(str(tmp_path / "trace_case.csv"))
    assert coloured_fraction(tmp_path / "trace_case.png") > 0.005   # the five time histories are drawn
    assert np.array_equal(cli["u"], example["u"]) and cli["time"][-1] == STOP
    # and both are the model driven by the trace held over each 1 ms step
    times = np.arange(int(round(STOP / 1e-3))) * 1e-3
    loads = TraceLoads.from_csv(TRACE)(times)
    ref = np.array(held_input_reference(ShearerParams(), [0.0] * 10, [1e-3] * times.size,
                                        loads.tolist(), 1e-3))
    for j, name in enumerate(("u", "w", "theta", "phi1", "phi2")):
        scale = np.max(np.abs(ref[:, j]))
        assert np.max(np.abs(cli[name][1:] - ref[:, j])) < 1e-9 * scale, name
