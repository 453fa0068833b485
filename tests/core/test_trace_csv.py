"""Load traces as data loggers write them: every accepted form loads to exactly the
loads of the plain CSV of the same data; every refusal names file, line, column
and what was expected; the normalized file is what fmpy reads."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy.util import read_csv

from shearer_core import TraceLoads
from shearer_cli.cli import main as shearer
from shearer_core.trace_csv import fmpy_csv, parse_columns

ROOT = Path(__file__).resolve().parents[2]
FMPY = Path(sys.executable).with_name("fmpy")

# The reference data, in s and N, as decimal text.
PLAIN = """time,f1,f2,f3,f4
0,800,1320,1015.062067,-1272.75
0.01,873.4258714,1228.544907,998.4445748,1197.974343
0.025,0.5,-3e2,12,7
0.0413,1005,1015,-2.675,0.29
"""
# The same data written by hand in ms and kN (not computed: the conversion is what is tested).
# 41.3 ms, 1.005 and 1.015 kN: multiplying the float by 1e-3 or 1e3 misses the float of the
# decimal by one ulp (41.3 * 1e-3 = 0.041299999999999996), so only an exact conversion passes.
MS = ["0", "10", "25", "41.3"]
KN = [["0.8", "1.32", "1.015062067", "-1.27275"],
      ["0.8734258714", "1.228544907", "0.9984445748", "1.197974343"],
      ["0.0005", "-0.3", "0.012", "0.007"],
      ["1.005", "1.015", "-0.002675", "0.00029"]]
S_N = [line.split(",") for line in PLAIN.splitlines()[1:]]


def rows(sep, data, comma=False):
    out = [sep.join(row) for row in data]
    return [line.replace(".", ",") for line in out] if comma else out


def in_kn_and_ms():
    return [[t] + f for t, f in zip(MS, KN)]


FORMS = {
    "plain": PLAIN,
    "utf8 BOM, CRLF": "\ufeff" + PLAIN.replace("\n", "\r\n"),
    "CR line ends": PLAIN.replace("\n", "\r"),
    "semicolons, decimal comma": "\n".join(["time;f1;f2;f3;f4"] + rows(";", S_N, comma=True)) + "\n",
    "semicolons, decimal point": "\n".join(["time;f1;f2;f3;f4"] + rows(";", S_N)) + "\n",
    "tabs": "\n".join(["time\tf1\tf2\tf3\tf4"] + rows("\t", S_N)) + "\n",
    "tabs, decimal comma": "\n".join(["time\tf1\tf2\tf3\tf4"] + rows("\t", S_N, comma=True)) + "\n",
    "header case and spaces": "\n".join([" Time , F1,f2 ,  F3,F4 "] + rows(",", S_N)),
    "quoted header and cells, spaces": "\n".join(['"time", "f1" ,"F2","f3","f4"'] +
                                                 [", ".join(f'"{c}"' for c in row) for row in S_N]) + "\n",
    "trailing separators and blank lines": "\n".join(["time;f1;f2;f3;f4;"] + [r + ";" for r in rows(";", S_N, True)]
                                                     + ["", ";;;;;", "   ", ""]),
    "units row s, N": "\n".join(["time,f1,f2,f3,f4", "s,N,N,N,N"] + rows(",", S_N)) + "\n",
    "units row ms, kN": "\n".join(["time,f1,f2,f3,f4", "ms,kN,kN,kN,kN"] + rows(",", in_kn_and_ms())) + "\n",
    "units row in brackets": "\n".join(["time;f1;f2;f3;f4", "[ms];[kN];(kN);[ kN ];(kN)"] +
                                       rows(";", in_kn_and_ms(), comma=True)) + "\n",
    "units row, case, some blank": "\n".join(["time,f1,f2,f3,f4", "MS,kn,KN,,"] +
                                             [",".join(r[:3] + s[3:]) for r, s in zip(in_kn_and_ms(), S_N)]),
    "units in the header": "\n".join(["time [ms],f1 [kN],f2 (kN),f3 [N],f4"] +
                                     [",".join(r[:3] + s[3:]) for r, s in zip(in_kn_and_ms(), S_N)]),
    "extra columns, other order": "\n".join(["f4,T_oil,f3,time,f2,f1"] +
                                            [",".join([r[4], "42.5", r[3], r[0], r[2], r[1]]) for r in S_N]),
}


def write(tmp_path, text, name="trace.csv", encoding="utf-8"):
    path = tmp_path / name
    path.write_bytes(text.encode(encoding))
    return path


@pytest.fixture
def plain(tmp_path):
    return TraceLoads.from_csv(write(tmp_path, PLAIN, "plain.csv"))


def test_the_plain_reference_is_float_of_each_decimal_cell(plain):
    expected = np.array([[float(x) for x in row] for row in S_N])
    assert np.array_equal(np.column_stack([plain.time, plain.loads]), expected)


@pytest.mark.parametrize("form", FORMS)
def test_every_form_loads_to_exactly_the_plain_loads(tmp_path, plain, form):
    trace = TraceLoads.from_csv(write(tmp_path, FORMS[form]))
    assert np.array_equal(trace.time, plain.time), trace.time
    assert np.array_equal(trace.loads, plain.loads), trace.loads


def test_other_column_names_through_a_mapping(tmp_path, plain):
    text = "\n".join(["Zeit;Fx_left;Fy_left;FX_RIGHT;Fy_right", "ms;kN;kN;kN;kN"] +
                     rows(";", in_kn_and_ms(), comma=True))
    path = write(tmp_path, text)
    columns = {"time": "zeit", "f1": "Fx_left", "f2": "fy_left", "f3": "Fx_right", "f4": "Fy_Right"}
    trace = TraceLoads.from_csv(path, columns=columns)
    assert np.array_equal(trace.time, plain.time) and np.array_equal(trace.loads, plain.loads)
    assert parse_columns("time=zeit; f1 = Fx_left;f2=fy_left;f3=Fx_right;f4=Fy_Right;") == columns
    with pytest.raises(ValueError, match="no column 'time'"):
        TraceLoads.from_csv(path)


def refusal(tmp_path, text, columns=None, encoding="utf-8"):
    path = write(tmp_path, text, encoding=encoding)
    with pytest.raises(ValueError) as refused:
        TraceLoads.from_csv(path, columns=columns)
    message = str(refused.value)
    assert message.startswith(f"{path}, line ") or message.startswith(f"{path}:"), message
    return message


H = "time,f1,f2,f3,f4\n"


@pytest.mark.parametrize("text, words", [
    (H + "s,N,kg,N,N\n0,1,1,1,1\n1,1,1,1,1\n", ("line 2", "column 3 ('f2')", "unknown unit 'kg'", "expected N or kN")),
    (H + "min,N,N,N,N\n0,1,1,1,1\n1,1,1,1,1\n", ("line 2", "column 1 ('time')", "'min'", "expected s or ms")),
    ("time [h],f1,f2,f3,f4\n0,1,1,1,1\n1,1,1,1,1\n", ("line 1", "column 1 ('time')", "'h'", "expected s or ms")),
    ("time [s],f1,f2,f3,f4\nms,N,N,N,N\n0,1,1,1,1\n1,1,1,1,1\n", ("line 2", "column 1", "contradicts", "one unit")),
    ("time,f1,f2,f4\n0,1,1,1\n1,1,1,1\n", ("line 1", "no column 'f3'", "expected columns time, f1, f2, f3, f4")),
    ("\n\nt,f1,f2,f3,f4\n0,1,1,1,1\n1,1,1,1,1\n", ("line 3", "no column 'time'", "expected columns")),
    (H.replace("f2", "f1") + "0,1,1,1,1\n1,1,1,1,1\n", ("line 1", "'f1' appears 2 times", "columns 2, 3", "once")),
    (H + "0,1,1,1,1\n1,1,1,1,1\n2,1,abc,1,1\n", ("line 4", "column 3 ('f2')", "'abc'", "expected a finite number")),
    (H + "0,1,1,1,1\n1,1,1,1\n", ("line 3", "column 5 ('f4')", "empty cell", "expected a finite number")),
    (H + "0,1,1,1,1\n1,1,,1,1\n", ("line 3", "column 3 ('f2')", "empty cell", "expected a finite number")),
    (H + "0,1,1,1,1\nnan,1,1,1,1\n2,1,1,1,1\n", ("line 3", "column 1 ('time')", "'nan', not finite", "expected")),
    (H + "0,1,1,1,1\n1,1,1,NaN,1\n", ("line 3", "column 4 ('f3')", "'NaN', not finite", "expected a finite")),
    (H + "0,1,1,1,1\n1,1,1,1,-inf\n", ("line 3", "column 5 ('f4')", "'-inf', not finite")),
    (H + "0,1,1,1,1\n1,1,1,1,1e999\n", ("line 3", "column 5 ('f4')", "overflows", "expected a finite")),
    (H + "0,1,1,1,1\n1,1,1,1,1\n1,1,1,1,1\n", ("line 4", "column 1 ('time')", "repeats 1.0 s (line 3)",
                                                  "expected strictly increasing")),
    (H + "0,1,1,1,1\n\n2,1,1,1,1\n\n1,1,1,1,1\n", ("line 6", "column 1", "goes back from 2.0 s (line 4)",
                                                      "strictly increasing")),
    ("time;f1;f2;f3;f4\n0;1;1;1;1\n1;1,5.0;1;1;1\n", ("line 3", "column 2 ('f1')", "'1,5.0'", "decimal comma")),
    (H + "0,1,1,1,1\n1,1,1,1,0x10\n", ("line 3", "column 5", "'0x10'")),
    (H + "0,1,1,1,1\n", ("at least two samples", "found 1")),
    (H, ("at least two samples", "found 0")),
    ("\n\n", ("empty load trace", "expected a header")),
])
def test_a_bad_trace_is_refused_naming_file_line_column_and_expectation(tmp_path, text, words):
    message = refusal(tmp_path, text)
    for word in words:
        assert word in message, message


def test_a_mapped_column_that_is_missing_is_named_with_its_mapping(tmp_path):
    message = refusal(tmp_path, H + "0,1,1,1,1\n1,1,1,1,1\n", columns={"f1": "Fx_left"})
    assert "line 1: no column 'Fx_left' (mapped from f1)" in message
    assert "expected columns time, Fx_left, f2, f3, f4" in message


def test_a_mapped_column_is_named_by_position_file_name_and_load(tmp_path):
    message = refusal(tmp_path, "t,Fx,f2,f3,f4\n0,1,1,1,1\n1,x,1,1,1\n", columns={"time": "T", "f1": "fx"})
    assert "line 3, column 2 ('Fx', f1): found 'x'" in message


def test_a_file_that_is_not_utf8_is_refused_naming_the_line(tmp_path):
    message = refusal(tmp_path, H + "0,1,1,1,1\n1,1,1,1,1 # 20 \u00b0C\n", encoding="latin-1")
    assert "line 3" in message and "0xb0" in message and "expected UTF-8" in message


@pytest.mark.parametrize("text, words", [
    ("f1Fx_left", ("trace_columns", "'f1Fx_left' is not NAME=COLUMN", "expected e.g. f1=Fx_left")),
    ("f1=", ("trace_columns", "'f1=' is not NAME=COLUMN")),
    ("=Fx", ("'=Fx' is not NAME=COLUMN",)),
    ("f5=Fx", ("trace_columns", "unknown name(s) f5", "expected names among time, f1, f2, f3, f4")),
])
def test_a_bad_column_mapping_is_refused_naming_the_parameter(text, words):
    with pytest.raises(ValueError) as refused:
        parse_columns(text, "trace_columns")
    for word in words:
        assert word in str(refused.value), str(refused.value)


def test_a_bad_mapping_given_to_from_csv_is_refused(tmp_path):
    path = write(tmp_path, PLAIN)
    with pytest.raises(ValueError, match=r"unknown name\(s\) F1"):
        TraceLoads.from_csv(path, columns={"F1": "f1"})
    with pytest.raises(ValueError, match="the column for f2 must be a non-empty name"):
        TraceLoads.from_csv(path, columns={"f2": " "})


def test_fmpy_csv_is_plain_and_reads_back_bit_for_bit(plain):
    text = fmpy_csv(plain.time, plain.loads)
    assert text.splitlines()[0] == "time,f1,f2,f3,f4"
    assert text.splitlines()[1] == "0.0,800.0,1320.0,1015.062067,-1272.75"
    awkward = np.array([[0.1 + 0.2, 1 / 3, -2e-300, 12345678.901234567, np.nextafter(1.0, 2.0)]])
    reread = np.array([[float(x) for x in line.split(",")] for line in
                       fmpy_csv(awkward[:, 0], awkward[:, 1:]).splitlines()[1:]])
    assert np.array_equal(reread, awkward)


def test_normalize_command_writes_what_fmpy_reads_as_the_plain_data(tmp_path, plain, capsys):
    logger = write(tmp_path, "\ufeff" + "\r\n".join(["Zeit;Fx_left;F2;F3;F4;", "[ms];[kN];[kN];[kN];[kN];"] +
                                                     rows(";", in_kn_and_ms(), comma=True)) + "\r\n")
    out = tmp_path / "normalized.csv"
    assert shearer(["trace", "normalize", str(logger), str(out), "--columns", "time=Zeit;f1=Fx_left"]) == 0
    assert f"wrote {out}: 4 samples" in capsys.readouterr().out
    table = read_csv(str(out))
    assert table.dtype.names == ("time", "f1", "f2", "f3", "f4")
    assert np.array_equal(table["time"], plain.time)
    assert np.array_equal(np.column_stack([table[n] for n in ("f1", "f2", "f3", "f4")]), plain.loads)


@pytest.mark.parametrize("extra, words", [
    ([], ("line 1", "no column 'time'")),
    (["--columns", "time"], ("--columns", "'time' is not NAME=COLUMN")),
])
def test_normalize_command_reports_a_refusal_without_a_traceback(tmp_path, capsys, extra, words):
    logger = write(tmp_path, "Zeit;f1;f2;f3;f4\n0;1;1;1;1\n1;1;1;1;1\n")
    out = tmp_path / "normalized.csv"
    assert shearer(["trace", "normalize", str(logger), str(out)] + extra) == 1
    error = capsys.readouterr().err
    assert error.startswith("shearer trace normalize: ") and "Traceback" not in error
    for word in words:
        assert word in error, error
    assert not out.exists()


def test_a_normalized_logger_trace_drives_the_fmu_in_fmpy_like_the_plain_trace(coal_shearer_fmu, tmp_path):
    """The shipped trace rewritten as a logger would (BOM, CRLF, ';', decimal comma,
    units row, own names), normalized, run by `fmpy simulate --input-file`, gives the
    same results as the plain trace."""
    shipped = ROOT / "examples" / "traces" / "cutting_load_trace.csv"
    lines = shipped.read_text().splitlines()[1:120]     # 1.19 s of samples
    logger = ["Zeit;Fx_left;Fy_left;Fx_right;Fy_right", "s;N;N;N;N"] + [line.replace(",", ";").replace(".", ",")
                                                                        for line in lines]
    logger_path = write(tmp_path, "\ufeff" + "\r\n".join(logger) + "\r\n", "logger.csv")
    plain_path = write(tmp_path, "\n".join(["time,f1,f2,f3,f4"] + lines) + "\n", "plain.csv")
    normalized = tmp_path / "normalized.csv"
    assert shearer(["trace", "normalize", str(logger_path), str(normalized), "--columns",
                    "time=zeit;f1=fx_left;f2=fy_left;f3=fx_right;f4=fy_right"]) == 0
    results = {}
    for name, trace in (("plain", plain_path), ("normalized", normalized)):
        out = tmp_path / f"{name}_out.csv"
        subprocess.run([str(FMPY), "simulate", str(coal_shearer_fmu), "--input-file", str(trace),
                        "--output-interval", "0.001", "--stop-time", "0.2", "--output-file", str(out)],
                       check=True, capture_output=True, timeout=300)
        results[name] = read_csv(str(out))
    assert results["plain"].size == 201
    for name in ("u", "w", "theta", "phi1", "phi2", "F_walk1"):
        assert np.array_equal(results["plain"][name], results["normalized"][name]), name
    assert np.ptp(results["plain"]["phi1"]) > 0      # the loads did drive it
