"""Core speed: ns per RK4 step, python and numba backends against a C build of the same equations.

    .venv/bin/python bench/bench_core.py [--full] [--quick] [--out DIR]

The paper's case, 30 s at dt = 1e-4 s (300k steps; --quick: 3 s). `simulate` includes the
load sampling and the observables of every state; `integrate_into` is the RK4
loop alone, which is what the C build (shearer_codegen.codegen_c) compares with.
The python backend runs 3 s (30k steps) unless --full (--quick: 0.3 s).
"""
from __future__ import annotations

import tempfile

import numpy as np

from common import best_of, number, ratio, section_cli, show, table, verdict

T_END, DT = 30.0, 1e-4
TARGET_NUMBA_C = 1.3   # numba's RK4 loop <= 1.3 x C's


def _problem(t_end):
    from shearer_core import HarmonicLoads, ShearerParams
    from shearer_core.simulation import sample_loads, stage_times

    params = ShearerParams()
    n_steps, times = stage_times(t_end, DT)
    return params, n_steps, sample_loads(HarmonicLoads(), times)


def _integrate_with(engine, params, n_steps, table):
    from shearer_codegen.codegen_c import N_PORT

    out = engine.zeros(n_steps + 1, 10)
    engine.integrate_into(engine.vector([0.0] * 10), DT, n_steps, engine.matrix(table),
                          engine.vector([0.0] * N_PORT), engine.params(params.as_tuple()), 1, out,
                          engine.zeros(10), engine.zeros(6, 10))
    return np.asarray(out)


def _c_kernel():
    from shearer_codegen import codegen_c

    try:
        return codegen_c.CKernel(codegen_c.build(tempfile.mkdtemp(prefix="shearer_c_")))
    except codegen_c.CompilerUnavailable as error:
        print(f"  C build skipped: {error}")
        return None


def main(full=False, quick=False) -> dict:
    from shearer_codegen.codegen_c import N_PORT
    from shearer_core import HarmonicLoads, backend, simulate
    from shearer_core.model import OBSERVABLES

    t_end = T_END / 10 if quick else T_END
    params, n, table = _problem(t_end)
    figures = {"steps": n, "dt": DT, "t_end": t_end}
    rows = []
    c = _c_kernel()
    if c is not None:
        p = np.array(params.as_tuple())
        figures["c_integrate_ns"] = best_of(lambda: c.integrate(np.zeros(10), DT, n, table, np.zeros(N_PORT), p), 5)[0] / n * 1e9

        def c_simulate():
            _, states = c.integrate(np.zeros(10), DT, n, table, np.zeros(N_PORT), p)
            return c.observe(states, p, len(OBSERVABLES))
        figures["c_simulate_ns"] = best_of(c_simulate, 3)[0] / n * 1e9
        rows += [("C (cc -O2): integrate, RK4 loop", figures["c_integrate_ns"], "ns/step"),
                 ("C: integrate + observe (what simulate computes)", figures["c_simulate_ns"], "ns/step")]
    numba_engine = backend.get("numba")
    if numba_engine.name == "numba":
        _integrate_with(numba_engine, params, 10, table[:21])   # JIT cache load / compile
        simulate(params, HarmonicLoads(), 0.01, DT, backend="numba")
        t, states = best_of(lambda: _integrate_with(numba_engine, params, n, table), 5)
        figures["numba_integrate_ns"] = t / n * 1e9
        figures["numba_simulate_ns"] = best_of(
            lambda: simulate(params, HarmonicLoads(), t_end, DT, backend="numba"), 3)[0] / n * 1e9
        rows += [("numba: integrate_into, RK4 loop", figures["numba_integrate_ns"], "ns/step"),
                 ("numba: simulate()", figures["numba_simulate_ns"], "ns/step")]
        if c is not None:
            _, c_states = c.integrate(np.zeros(10), DT, n, table, np.zeros(N_PORT), p)
            figures["numba_equals_c_bitwise"] = bool(np.array_equal(states, c_states))
            figures["ratio_numba_c_integrate"] = figures["numba_integrate_ns"] / figures["c_integrate_ns"]
            figures["ratio_numba_c_simulate"] = figures["numba_simulate_ns"] / figures["c_simulate_ns"]
            rows += [("numba / C, RK4 loop (target <= 1.3)", figures["ratio_numba_c_integrate"], "x"),
                     ("numba / C, simulate vs integrate + observe", figures["ratio_numba_c_simulate"], "x"),
                     ("numba and C states bit-identical", figures["numba_equals_c_bitwise"], "")]
    python_t_end = t_end if full else t_end / 10
    figures["python_t_end"] = python_t_end
    python_steps = round(python_t_end / DT)
    figures["python_simulate_ns"] = best_of(
        lambda: simulate(params, HarmonicLoads(), python_t_end, DT, backend="python"), 1)[0] / python_steps * 1e9
    rows.append((f"python: simulate() over {python_t_end:g} s", figures["python_simulate_ns"], "ns/step"))
    if "numba_simulate_ns" in figures:
        figures["ratio_python_numba"] = figures["python_simulate_ns"] / figures["numba_simulate_ns"]
        rows.append(("python / numba, simulate()", figures["ratio_python_numba"], "x"))
    show(f"core: the paper's case, {t_end:g} s at dt = {DT:g} s ({n:,} RK4 steps)", rows)
    return figures


def markdown(f) -> str:
    """The section's table and target, from main's figures."""
    rows = []
    c, numba = "c_integrate_ns" in f, "numba_integrate_ns" in f
    if c:
        rows += [("C (cc -O2), RK4 loop (`integrate`)", number(f["c_integrate_ns"]), "1")]
    if numba:
        rows += [("numba, RK4 loop (`integrate_into`)", number(f["numba_integrate_ns"]),
                  ratio(f["numba_integrate_ns"], f["c_integrate_ns"], "ns") if c else "-")]
    if c:
        rows += [("C, integrate + observe (what `simulate()` computes)", number(f["c_simulate_ns"]), "1")]
    if numba:
        rows += [("numba, `simulate()` (loads, RK4, observables, result)", number(f["numba_simulate_ns"]),
                  ratio(f["numba_simulate_ns"], f["c_simulate_ns"], "ns") if c else "-")]
    rows += [(f"python, `simulate()` (over {f['python_t_end']:g} s)", number(f["python_simulate_ns"]),
              ratio(f["python_simulate_ns"], f["numba_simulate_ns"], "ns") + " of numba's" if numba else "-")]
    text = (f"ns per RK4 step, the paper's case, {f['t_end']:g} s at dt = {f['dt']:g} s ({f['steps']:,} steps); "
            "ratios to the C row above (python: to numba's `simulate()`).\n\n"
            + table(("what", "ns/step", "ratio"), rows) + "\n")
    if c and numba:
        text += (f"\nnumba and C states bit-identical in this run: {'yes' if f['numba_equals_c_bitwise'] else 'NO'}."
                 f"\n\nTarget: numba's RK4 loop <= {TARGET_NUMBA_C:g} x C's: "
                 f"**{verdict(f['ratio_numba_c_integrate'], TARGET_NUMBA_C)}**, "
                 f"{ratio(f['numba_integrate_ns'], f['c_integrate_ns'], 'ns')}.\n")
    return text


if __name__ == "__main__":
    raise SystemExit(section_cli(__doc__, "core", main, markdown, extra=lambda parser: parser.add_argument(
        "--full", action="store_true", help="the python backend over the whole run, not a tenth of it")))
