"""bench/README.md's figures are its run's: every ratio it states equals its own numerator
over its denominator as printed, every median the median of the values printed with it, every
split ("T us = a + b + c", the FMU table's doStep) adds up to its total as printed, and
every section's tables sit between markers, headed by the run that wrote them
(bench/update_readme.py pastes out/bench/<section>.md, what `make bench` writes)."""
from __future__ import annotations

import re
import statistics
import sys
from decimal import Decimal

import pytest

from layering import ROOT

README = ROOT / "bench" / "README.md"
NUMBER = r"-?\d[\d,]*(?:\.\d+)?"
# "R x (A unit / B unit)", the form bench/common.py `ratio` prints
RATIO = re.compile(rf"({NUMBER}) x \(({NUMBER})(?: [^\s/()]+)? / ({NUMBER})(?: [^\s/()]+)?\)")
MEDIAN = re.compile(rf"median ({NUMBER}) of \[((?:{NUMBER}(?:, )?)+)\]")
# "T unit = a + b + c", the FMU table's doStep split (bench/bench_fmu.py)
SUM = re.compile(rf"({NUMBER})(?: [^\s=+]+)? = ((?:{NUMBER} \+ )+{NUMBER})")
# any "1.13x", "1.13 x" not followed by a number ("4 x 4" is a size, not a ratio) nor a
# target's bound ("<= 1.3 x C's": a threshold, no measurement)
ANY_RATIO = re.compile(rf"(?<![\w.])(?<!<= ){NUMBER} ?x(?![\w])(?! ?\d)")


def _value(text):
    return Decimal(text.replace(",", ""))


def _half_unit(text):
    """Half a unit of the last printed digit: how far the printed value may be from the true one."""
    digits = text.split(".")[1] if "." in text else ""
    return Decimal(5) * Decimal(10) ** -(len(digits) + 1)


def ratio_is_consistent(r, a, b) -> bool:
    """R, A, B as printed: some true A, B within their rounding give a ratio within R's."""
    (ra, rb, rr) = (_half_unit(t) for t in (a, b, r))
    a, b, r = _value(a), _value(b), _value(r)
    low = (a - ra) / (b + rb) if b + rb > 0 else Decimal("-Infinity")
    high = (a + ra) / (b - rb) if b - rb > 0 else Decimal("Infinity")
    return low - rr <= r <= high + rr


def median_is_consistent(m, values) -> bool:
    shown = [_value(v) for v in values.split(", ")]
    slack = max(_half_unit(v) for v in values.split(", ")) + _half_unit(m)
    return abs(_value(m) - statistics.median(shown)) <= slack


def sum_is_consistent(total, parts) -> bool:
    """The parts as printed add up to the total as printed, within their roundings."""
    parts = parts.split(" + ")
    slack = _half_unit(total) + sum(_half_unit(p) for p in parts)
    return abs(_value(total) - sum(_value(p) for p in parts)) <= slack


def check(text) -> list:
    """Every problem with the ratios, medians and sums of a README text."""
    problems = [f"{m.group(0)!r}: {m.group(2)} / {m.group(3)} is not {m.group(1)}"
                for m in RATIO.finditer(text) if not ratio_is_consistent(*m.groups())]
    problems += [f"{m.group(0)!r}: the median of those is not {m.group(1)}"
                 for m in MEDIAN.finditer(text) if not median_is_consistent(*m.groups())]
    problems += [f"{m.group(0)!r}: the parts do not add up to {m.group(1)}"
                 for m in SUM.finditer(text) if not sum_is_consistent(*m.groups())]
    stated = {m.start(1) for m in RATIO.finditer(text)}
    problems += [f"{m.group(0)!r} at {text[max(0, m.start() - 40):m.end() + 20]!r}: a ratio without "
                 "its numerator and denominator" for m in ANY_RATIO.finditer(text) if m.start() not in stated]
    return problems


def test_the_check_finds_the_issues_examples():
    """The two figures issue 19 found wrong, in the README's old words and in the checked form."""
    assert check("1.13 x (0.093 s / 0.060 s)") and check("1.124 x (35.0 us / 32.5 us)")
    assert check("Cold start <= 3 x: met, 1.13 x** (0.093 s against 0.060 s)")   # operands not stated
    assert check("median 1.124 of [1.000, 1.100, 1.300]")
    assert check("1.55 x (0.093 s / 0.060 s)") == check("1.077 x (35.0 us / 32.5 us)") == []
    assert check("median 1.10 of [1.0, 1.1, 1.3]") == [] and check("16 members, 4 x 4 grid") == []
    assert check("target <= 1.3 x C's: met, 1.09 x (672 ns / 616 ns)") == []
    assert check("0.028 x (0.0017 s / 0.060 s)") == []     # 0.0283: within the operands' rounding
    assert check("| 6.36 us = 0.61 + 2.48 + 3.38 |") and check("3.37 us = 0.61 + 0.00 + 2.70")
    assert check("| 6.36 us = 0.61 + 2.48 + 3.28 |") == check("1.00 us = -0.02 + 0.50 + 0.52") == []


def test_every_ratio_median_and_sum_in_bench_readme_agrees_with_its_figures():
    text = README.read_text()
    assert len(RATIO.findall(text)) >= 10      # the tables are there: the check is not vacuous
    assert len(SUM.findall(text)) >= 5         # the doStep split of each FMU
    assert check(text) == []


def test_every_section_is_a_pasted_run():
    sys.path.insert(0, str(ROOT / "bench"))
    try:
        import run_all
        import update_readme
    finally:
        sys.path.remove(str(ROOT / "bench"))
    text = README.read_text()
    assert update_readme.sections(text) == list(run_all.SECTIONS)
    for name in run_all.SECTIONS:
        block = re.search(update_readme.BLOCK.format(name=name), text, re.S).group(2)
        assert block.startswith(f"<!-- section {name}; "), name
        assert re.search(r"Measured \d{4}-\d\d-\d\d \d\d:\d\d UTC by `python bench/", block), name


@pytest.mark.parametrize("script", ["bench_core", "bench_fmu", "bench_scipy", "bench_startup", "bench_memory",
                                    "bench_dask", "bench_targets", "run_all", "update_readme", "coupling_error", "fmu_probe"])
def test_every_bench_script_answers_help_without_running(script):
    import subprocess
    done = subprocess.run([sys.executable, str(ROOT / "bench" / f"{script}.py"), "--help"], capture_output=True,
                          text=True, timeout=60, cwd=ROOT)
    assert done.returncode == 0 and done.stdout.startswith("usage:"), done.stderr[-2000:]
    assert "==" not in done.stdout        # no section's figures were printed


def test_update_readme_pastes_a_runs_files_verbatim_and_refuses_a_quick_run(tmp_path):
    import subprocess
    readme = tmp_path / "README.md"
    readme.write_text("intro\n<!-- bench:core -->\nold\n<!-- /bench:core -->\n<!-- bench:fmu -->\nkept\n"
                      "<!-- /bench:fmu -->\n")
    run = tmp_path / "run"
    run.mkdir()
    table = "<!-- section core; full run -->\nMeasured ...\n\n| a | b |\n| --- | ---: |\n| x | 1.55 x (0.093 s / 0.060 s) |\n"
    (run / "core.md").write_text(table)
    script = [sys.executable, str(ROOT / "bench" / "update_readme.py"), str(run), "--readme", str(readme)]
    assert subprocess.run(script, capture_output=True, text=True).returncode == 0
    assert readme.read_text() == ("intro\n<!-- bench:core -->\n" + table + "<!-- /bench:core -->\n"
                                  "<!-- bench:fmu -->\nkept\n<!-- /bench:fmu -->\n")
    (run / "core.md").write_text(table.replace("full run", "QUICK run"))
    done = subprocess.run(script, capture_output=True, text=True)
    assert done.returncode == 2 and "--quick run" in done.stderr and readme.read_text().count(table) == 1
    (run / "scipy.md").write_text(table)        # no markers for it
    done = subprocess.run(script + ["--allow-quick"], capture_output=True, text=True)
    assert done.returncode == 2 and "no <!-- bench:scipy -->" in done.stderr


def test_the_same_paste_fills_another_documents_markers():
    """bench/coupling_error.py --docs pastes docs/cosimulation.md's tables with update_readme's
    paste, under its own marker: that block changes, a bench block of the same name does not."""
    sys.path.insert(0, str(ROOT / "bench"))
    try:
        import update_readme
    finally:
        sys.path.remove(str(ROOT / "bench"))
    text = ("<!-- bench:spring -->\nkept\n<!-- /bench:spring -->\n"
            "<!-- coupling_error:spring -->\nold\n<!-- /coupling_error:spring -->\n")
    pasted = update_readme.paste(text, "spring", "| new |", marker="coupling_error", document="docs/x.md")
    assert pasted == text.replace("\nold\n", "\n| new |\n")
    assert update_readme.block(pasted, "spring", "coupling_error") == "| new |\n"
    assert update_readme.block(pasted, "spring") == "kept\n"
    assert update_readme.sections(pasted, "coupling_error") == ["spring"]
    with pytest.raises(ValueError, match="docs/x.md has no <!-- coupling_error:chamber -->"):
        update_readme.paste(text, "chamber", "| new |", marker="coupling_error", document="docs/x.md")
