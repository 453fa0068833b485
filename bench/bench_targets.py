"""Issue 27's targets in one run: core against a bare C RK4 with the platform's sin/cos, the pythonfmu
FMU's cold start against the no-physics FMU, and the bits.

    .venv/bin/python bench/bench_targets.py [--rounds N] [--quick] [--out DIR]
    make bench-targets          # the same through run_all (writes out/bench/targets.md), about a minute

Each round runs every side BEST_OF times, the sides taking turns, so both meet the same load, and
keeps each side's best; the targets are judged on the median over the rounds of the ratio within
a round (at least 3 rounds; single runs vary by 50 % on a shared machine).
- core: numba's `simulate()` of the paper's case, 30 s at dt = 1e-4 s (300,000 RK4 steps: loads,
  RK4, observables, result), against the same work in bare C: shearer_codegen.codegen_c's
  benchmark source (the kernel's cse'd equations, integrator.py's RK4, integrate + observe) with
  the kernel's own sin/cos calls turned into libm's (common.platform_libm), built `gcc -O3` (no
  -ffp-contract=off, nothing else); and numba's RK4 loop (`integrate_into`) against C's alone.
- cold start: instantiate to the end of the first doStep, fresh process each, an empty per-user
  cache (bench/fmu_probe.py startup), CoalShearer with its default compiled C doStep against
  NullShearer (the same glue and variables, a doStep that copies an input).
- bits: numba's and the C doStep's 30 s runs at 1 ms of the paper and guided presets against the
  digests of tests/fixtures/bits_before_arm_torques.json (recorded before issue 27's sincos).
--quick: one round, 3 s of the core case (its table says so).
"""
from __future__ import annotations

import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench_core import DT, T_END, _integrate_with, _problem
from common import ROOT, coal_shearer_fmu, fresh, median_of, null_fmu, number, platform_libm, section_cli, show, table

ROUNDS = 5
BEST_OF = 3          # turns of each side in a round (a lone run on the shared machine varies by 50 %)
TARGET_CORE = 1.3    # issue 27: core simulate() <= 1.3 x a bare C RK4 (gcc -O3, the platform's sin/cos)
TARGET_COLD = 2.5    # issue 27: the pythonfmu FMU's cold start <= 2.5 x the no-physics FMU's
FIXTURE = ROOT / "tests" / "fixtures" / "bits_before_arm_torques.json"
BIT_PRESETS = ("paper", "guided")


def bare_c(directory) -> tuple:
    """(CKernel, the compiler's name): the benchmark C with the platform's sin/cos, gcc -O3 (cc if
    there is no gcc)."""
    from shearer_codegen import codegen_c

    cc = shutil.which("gcc") or codegen_c.compiler()
    if cc is None:
        raise codegen_c.CompilerUnavailable("no C compiler: the core target needs one")
    source, library = Path(directory) / "bare_rk4.c", Path(directory) / "bare_rk4.so"
    source.write_text(platform_libm(codegen_c.generate_c()))
    done = subprocess.run([cc, "-O3", "-fPIC", "-shared", "-o", str(library), str(source), "-lm"],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{cc} could not build the bare C ({done.returncode}):\n{done.stderr[-3000:]}")
    return codegen_c.CKernel(library), Path(cc).name


def _timed(function) -> float:
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def _core_runs(t_end):
    """name -> a function running that side once: numba simulate / integrate_into, C's."""
    from shearer_codegen.codegen_c import N_PORT
    from shearer_core import HarmonicLoads, backend, simulate
    from shearer_core.model import OBSERVABLES

    params, n, loads = _problem(t_end)
    p = np.array(params.as_tuple())
    c, compiler = bare_c(tempfile.mkdtemp(prefix="shearer_bare_c_"))
    engine = backend.get("numba")
    if engine.name != "numba":
        raise RuntimeError("the core target measures the numba backend: install numba")

    def c_simulate():
        _, states = c.integrate(np.zeros(10), DT, n, loads, np.zeros(N_PORT), p)
        return c.observe(states, p, len(OBSERVABLES))

    runs = {"numba_simulate": lambda: simulate(params, HarmonicLoads(), t_end, DT, backend="numba"),
            "c_simulate": c_simulate, "numba_integrate": lambda: _integrate_with(engine, params, n, loads),
            "c_integrate": lambda: c.integrate(np.zeros(10), DT, n, loads, np.zeros(N_PORT), p)}
    simulate(params, HarmonicLoads(), 0.01, DT, backend="numba")    # JIT cache load / compile
    return runs, n, compiler


def _startup(fmu) -> float:
    with tempfile.TemporaryDirectory(prefix="shearer_cache_") as cache:
        return fresh(["startup", fmu], {"SHEARER_CACHE_DIR": cache})["instantiate_to_first_step_s"]


def bits() -> dict:
    """preset/engine -> whether its 30 s run at 1 ms has the fixture's digest (the bits before)."""
    sys.path.insert(0, str(ROOT / "tests"))
    try:
        import arm_torque_bits as reference
    finally:
        sys.path.remove(str(ROOT / "tests"))
    from shearer_core import compiled

    expected = json.loads(FIXTURE.read_text())
    c = compiled.load(compiled.build(tempfile.mkdtemp(prefix="shearer_bits_"), cc=None))
    found = {}
    for preset in BIT_PRESETS:
        found[f"do_step/{preset}/30s (C)"] = (reference.digest(reference.do_step_rows(c, preset, reference.STEPS))
                                              == expected[f"do_step/{preset}/30s"])
        found[f"simulate/{preset}/numba"] = (reference.digest(reference.simulate_rows("numba", preset))
                                             == expected[f"simulate/{preset}/numba"])
    return found


def main(quick=False, rounds=ROUNDS) -> dict:
    rounds = 1 if quick else max(3, rounds)
    t_end = T_END / 10 if quick else T_END
    runs, n, compiler = _core_runs(t_end)
    fmus = {"null": null_fmu(), "c": coal_shearer_fmu()}
    times = {name: [] for name in [*runs, "null_cold", "c_cold"]}
    for _ in range(rounds):    # a round's figure of each side: the best of its BEST_OF turns, the sides alternated
        best = {name: float("inf") for name in times}
        for _ in range(BEST_OF):
            for name, run in runs.items():
                best[name] = min(best[name], _timed(run) / n * 1e9)
            for key, fmu in fmus.items():
                best[f"{key}_cold"] = min(best[f"{key}_cold"], _startup(fmu))
        for name, value in best.items():
            times[name].append(value)
    within = lambda a, b: [x / y for x, y in zip(times[a], times[b])]
    figures = {"rounds": rounds, "best_of": BEST_OF, "t_end": t_end, "dt": DT, "steps": n, "compiler": compiler, "times": times,
               "core_ratios": within("numba_simulate", "c_simulate"),
               "integrate_ratios": within("numba_integrate", "c_integrate"),
               "cold_ratios": within("c_cold", "null_cold"), "bits": bits()}
    for key in ("core", "integrate", "cold"):
        figures[f"{key}_ratio"] = statistics.median(figures[f"{key}_ratios"])
    rows = [(f"{name}, round by round", ", ".join(number(v) for v in values), "ns/step" if "cold" not in name else "s")
            for name, values in times.items()]
    rows += [("core: numba simulate() / bare C integrate + observe, median", figures["core_ratio"], "x"),
             ("numba integrate_into / bare C integrate, median", figures["integrate_ratio"], "x"),
             ("cold start: CoalShearer / NullShearer, median", figures["cold_ratio"], "x")]
    rows += [(f"bits of {name} unchanged", same, "") for name, same in figures["bits"].items()]
    show(f"issue 27's targets: {rounds} round(s), each the best of {BEST_OF} turns a side", rows)
    return figures


def markdown(f) -> str:
    """The section's table and targets, from main's figures."""
    t, med = f["times"], statistics.median
    rows = [
        ("numba `simulate()` / bare C integrate + observe (target)", f"{number(med(t['numba_simulate']))} ns/step",
         f"{number(med(t['c_simulate']))} ns/step", median_of(f["core_ratios"])),
        ("numba `integrate_into` / bare C `integrate` (the RK4 loops)", f"{number(med(t['numba_integrate']))} ns/step",
         f"{number(med(t['c_integrate']))} ns/step", median_of(f["integrate_ratios"])),
        ("cold start, CoalShearer (compiled C doStep) / NullShearer (target)", f"{number(med(t['c_cold']))} s",
         f"{number(med(t['null_cold']))} s", median_of(f["cold_ratios"])),
    ]
    same = all(f["bits"].values())
    text = (f"{f['rounds']} round(s), each the best of {f['best_of']} turns of each side, the sides alternated; the paper's case, {f['t_end']:g} s at dt = {f['dt']:g} s "
            f"({f['steps']:,} steps); bare C: the benchmark C with libm's sin/cos, `{f['compiler']} -O3`; cold start: "
            "instantiate to the end of the first doStep, fresh process, empty cache. Medians of each side, and the "
            "median of the rounds' own ratios (the targets are judged on these).\n\n"
            + table(("pair", "numerator, median", "denominator, median", "ratio within each round"), rows) + "\n"
            f"\nBits against tests/fixtures/bits_before_arm_torques.json (30 s at 1 ms): "
            + ", ".join(f"{name} {'same' if ok else 'CHANGED'}" for name, ok in f["bits"].items()) + ".\n")
    targets = [(f"core <= {TARGET_CORE:g} x bare C", f["core_ratio"] <= TARGET_CORE, f" ({median_of(f['core_ratios'])})"),
               (f"cold start <= {TARGET_COLD:g} x NullShearer", f["cold_ratio"] <= TARGET_COLD,
                f" ({median_of(f['cold_ratios'])})"),
               ("bits unchanged", same, "")]
    return text + "\nTargets (issue 27): " + "; ".join(
        f"{what}: **{'met' if met else 'missed'}**{detail}" for what, met, detail in targets) + ".\n"


def _options(parser):
    parser.add_argument("--rounds", type=int, default=ROUNDS, help=f"rounds (at least 3; default {ROUNDS})")


if __name__ == "__main__":
    raise SystemExit(section_cli(__doc__, "targets", main, markdown, extra=_options))
