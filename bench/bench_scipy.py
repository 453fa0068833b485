"""RK4-numba against scipy's solve_ivp (RK45, DOP853) at matched final-state error.

    .venv/bin/python bench/bench_scipy.py [--quick] [--out DIR]

The paper's case from rest over T = 2 s (the model is chaotic after ~10 s, so
errors at a later time say nothing about the method). The error of a run is
max_i |x_i(T) - x_ref,i(T)| / max_t |x_ref,i|, x_ref from DOP853 at rtol
1e-13 (checked against RK4 at dt = 2.5e-5 s). For each RK4 step dt, the
solve_ivp rtol (atol = rtol * max|x_i|) that gives the same error is found by
bisection in log rtol; then both are timed. solve_ivp evaluates the numba
kernel (the backend's accelerations_into) through a Python right-hand side,
as a user would. --quick: dt = 1e-3 s only, a coarser bisection.
"""
from __future__ import annotations

import numpy as np

from common import best_of, number, ratio, section_cli, show, table

T = 2.0
DTS = (1e-3, 1e-4)


def _setup():
    from shearer_core import HarmonicLoads, ShearerParams, backend, simulate
    from shearer_core._kernel import PORT
    from shearer_core.simulation import sample_loads, stage_times

    params, loads, engine = ShearerParams(), HarmonicLoads(), backend.get("numba")
    p, F, acc = engine.params(params.as_tuple()), engine.vector([0.0] * len(PORT)), engine.zeros(5)   # no port

    def rhs(t, x):
        engine.accelerations_into(x, loads(t), F, p, acc)
        return np.concatenate((x[5:], acc))

    def rk4(dt):
        """Final state of RK4 at step dt (only x0 and x(T) kept)."""
        n, times = stage_times(T, dt)
        table, out = engine.matrix(sample_loads(loads, times)), engine.zeros(2, 10)
        engine.integrate_into(engine.vector([0.0] * 10), dt, n, table, F, p, n, out,
                              engine.zeros(10), engine.zeros(6, 10))
        return np.asarray(out[1])

    fine = simulate(params, loads, T, 2.5e-5, backend=engine.name)
    scale = np.max(np.abs(np.hstack([fine.q, fine.qd])), axis=0)
    return rhs, rk4, scale, np.hstack([fine.q[-1], fine.qd[-1]])


def _solve(rhs, method, rtol, scale):
    from scipy.integrate import solve_ivp

    solution = solve_ivp(rhs, (0.0, T), np.zeros(10), method=method, rtol=rtol, atol=rtol * scale)
    if not solution.success:
        raise RuntimeError(solution.message)
    return solution.y[:, -1], solution.nfev


def _error(x, reference, scale):
    return float(np.max(np.abs(x - reference) / scale))


def _matched_rtol(rhs, method, target, reference, scale, iterations=14):
    """The largest rtol (log bisection in [1e-14, 1e-2]) whose error is <= target."""
    low, high = -14.0, -2.0            # log10 rtol: error(low) <= target < error(high)
    for _ in range(iterations):
        mid = 0.5 * (low + high)
        if _error(_solve(rhs, method, 10 ** mid, scale)[0], reference, scale) <= target:
            low = mid
        else:
            high = mid
    return 10 ** low


def main(quick=False) -> dict:
    rhs, rk4, scale, fine_end = _setup()
    dts, iterations = (DTS[:1], 8) if quick else (DTS, 14)
    reference, _ = _solve(rhs, "DOP853", 1e-13, scale)
    figures = {"T": T, "reference_vs_rk4_fine": _error(fine_end, reference, scale)}
    rows = [("reference check: DOP853 rtol 1e-13 vs RK4 dt 2.5e-5", figures["reference_vs_rk4_fine"],
             "(relative)")]
    rk4(1e-3)   # JIT
    for dt in dts:
        t_rk4, x = best_of(lambda: rk4(dt), 5)
        error = _error(x, reference, scale)
        key = f"dt_{dt:g}"
        figures[key] = {"rk4_s": t_rk4, "rk4_error": error, "rk4_steps": round(T / dt)}
        rows += [(f"RK4-numba dt = {dt:g} s: final-state error", error, ""),
                 ("  time", t_rk4 * 1e3, f"ms ({round(T / dt):,} steps, {4 * round(T / dt):,} evaluations)")]
        for method in ("RK45", "DOP853"):
            rtol = _matched_rtol(rhs, method, error, reference, scale, iterations)
            t_ivp, (x_ivp, nfev) = best_of(lambda: _solve(rhs, method, rtol, scale), 3)
            figures[key][method] = {"rtol": rtol, "error": _error(x_ivp, reference, scale), "s": t_ivp,
                                    "nfev": int(nfev), "speedup_rk4": t_ivp / t_rk4}
            rows += [(f"  {method} at rtol {rtol:.3g}: error", figures[key][method]["error"], ""),
                     ("    time", t_ivp * 1e3, f"ms ({nfev:,} evaluations)"),
                     ("    RK4-numba speedup", figures[key][method]["speedup_rk4"], "x")]
    show(f"scipy solve_ivp vs RK4-numba, paper's case over {T:g} s, matched final-state error", rows)
    return figures


def markdown(f) -> str:
    """The section's table, from main's figures."""
    rows = []
    for key in (k for k in f if k.startswith("dt_")):
        run = f[key]
        cells = [key[3:] + " s", f"{run['rk4_error']:.2g}", number(run["rk4_s"] * 1e3) + " ms"]
        for method in ("RK45", "DOP853"):
            m = run[method]
            cells += [f"{number(m['s'] * 1e3)} ms (rtol {m['rtol']:.2g}, {m['nfev']:,} evaluations)",
                      ratio(m["s"] * 1e3, run["rk4_s"] * 1e3, "ms")]
        rows.append(cells)
    return (f"Over T = {f['T']:g} s; error = max_i |x_i(T) - x_ref,i(T)| / max_t |x_ref,i|, reference DOP853 at "
            f"rtol 1e-13 ({f['reference_vs_rk4_fine']:.2g} from RK4 at dt = 2.5e-5 s); solve_ivp's rtol found by "
            "bisection to give RK4's error.\n\n"
            + table(("RK4 step", "RK4 error", "RK4-numba", "RK45", "RK45 / RK4", "DOP853", "DOP853 / RK4"), rows)
            + "\n")


if __name__ == "__main__":
    raise SystemExit(section_cli(__doc__, "scipy", main, markdown))
