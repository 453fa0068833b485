"""Sweeps: cost per member-step against single runs, and dask 1 vs 2 workers.

    .venv/bin/python bench/bench_dask.py [--quick] [--out DIR]

Overhead: a local sweep (numba) of the paper's 30 s run at 1 ms against the
same members run one by one with simulate(), and with simulate() plus the
metrics of the five coordinates (what a sweep computes per member).
dask: a 4 x 4 grid of 30 s runs at dt = 1e-4 s on a LocalCluster of 1 and
of 2 single-threaded worker processes; the cluster is started and its workers
warmed (JIT cache loaded) before the clock starts; it is the cluster that
--workers starts (shearer_studies.sweep.local_cluster). Best of 2 runs each.
--quick: 4 members over 1 s.
"""
from __future__ import annotations

import numpy as np

from common import best_of, number, ratio, section_cli, show, table, verdict

TARGET_SWEEP = 1.2   # a sweep's cost per member-step <= 1.2 x a single simulate()'s


def _grid(n):
    return {"k3": list(np.linspace(1.5e6, 2.5e6, n)), "c3": list(np.linspace(900.0, 1100.0, n))}


def overhead(members=16, t_end=30.0, dt=1e-3) -> dict:
    from shearer_core import HarmonicLoads, ShearerParams, simulate
    from shearer_studies.metrics import response_metrics
    from shearer_core.model import COORDINATES
    from shearer_studies.sweep import members_of, sweep

    base, loads = ShearerParams(), HarmonicLoads()
    spec = _grid(int(round(members ** 0.5)))
    params = [base.replace(**m) for m in members_of(spec)]
    simulate(base, loads, 0.01, dt)   # JIT

    def singles(with_metrics):
        for p in params:
            columns = simulate(p, loads, t_end, dt).columns()
            if with_metrics:
                for name in COORDINATES:
                    response_metrics(columns["time"], columns[name])

    steps = len(params) * round(t_end / dt)
    t_single = best_of(lambda: singles(False), 3)[0]
    t_single_metrics = best_of(lambda: singles(True), 3)[0]
    t_sweep = best_of(lambda: sweep(base, spec, loads, t_end, dt), 3)[0]
    figures = {"members": len(params), "t_end": t_end, "dt": dt,
               "single_ns": t_single / steps * 1e9, "single_metrics_ns": t_single_metrics / steps * 1e9,
               "sweep_ns": t_sweep / steps * 1e9}
    figures["ratio_sweep_single"] = t_sweep / t_single
    figures["ratio_sweep_single_metrics"] = t_sweep / t_single_metrics
    figures.update(_spectrum_lengths(simulate(base, loads, t_end, dt).columns()))
    show(f"sweep cost: {len(params)} members x {t_end:g} s at dt = {dt:g} s, numba, here (no dask)", [
        ("simulate(), one member after another", figures["single_ns"], "ns/member-step"),
        ("simulate() + response_metrics of 5 coordinates", figures["single_metrics_ns"], "ns/member-step"),
        ("sweep()", figures["sweep_ns"], "ns/member-step"),
        ("sweep / simulate (target <= 1.2)", figures["ratio_sweep_single"], "x"),
        ("sweep / (simulate + metrics)", figures["ratio_sweep_single_metrics"], "x"),
        ("metrics' spectrum: rfft at 8 x window length", figures["rfft_pad8_ms"],
         f"ms per coordinate (n = {figures['rfft_n']:,})"),
        ("  proposal: rfft at scipy.fft.next_fast_len of it", figures["rfft_fast_ms"],
         f"ms per coordinate (n = {figures['rfft_fast_n']:,})"),
    ])
    return figures


def _spectrum_lengths(columns) -> dict:
    """What metrics.amplitude_spectrum's FFT costs at its length and at the next fast length."""
    from scipy.fft import next_fast_len

    from shearer_studies.metrics import steady_window

    x = np.asarray(columns["u"])[steady_window(columns["time"])]
    n, fast = 8 * x.size, next_fast_len(8 * x.size, real=True)
    return {"rfft_n": n, "rfft_fast_n": fast,
            "rfft_pad8_ms": best_of(lambda: np.fft.rfft(x, n), 20)[0] * 1e3,
            "rfft_fast_ms": best_of(lambda: np.fft.rfft(x, fast), 20)[0] * 1e3}


def scaling(n=4, t_end=30.0, dt=1e-4) -> dict:
    from distributed import Client

    from shearer_core import HarmonicLoads, ShearerParams
    from shearer_studies.sweep import local_cluster, sweep

    base, loads, spec = ShearerParams(), HarmonicLoads(), _grid(n)
    sweep(base, {"k3": [2e6]}, loads, 0.01, dt)
    t_local, local = best_of(lambda: sweep(base, spec, loads, t_end, dt), 2)
    figures = {"members": n * n, "t_end": t_end, "dt": dt, "local_s": t_local}
    for workers in (1, 2):
        with local_cluster(workers) as cluster, Client(cluster) as client:   # as --workers starts it
            sweep(base, {"k3": [2e6] * workers}, loads, 0.01, dt, scheduler=client, chunk_size=1)  # warm
            t, result = best_of(lambda: sweep(base, spec, loads, t_end, dt, scheduler=client), 2)
        figures[f"workers_{workers}_s"] = t
        figures[f"workers_{workers}_identical"] = bool(local.table.equals(result.table))
    figures["speedup_2_vs_1"] = figures["workers_1_s"] / figures["workers_2_s"]
    show(f"dask: {n * n} members x {t_end:g} s at dt = {dt:g} s, LocalCluster (processes, 1 thread each)", [
        ("here, no dask", t_local, "s"),
        ("1 worker", figures["workers_1_s"], f"s (table identical to here: {figures['workers_1_identical']})"),
        ("2 workers", figures["workers_2_s"], f"s (table identical to here: {figures['workers_2_identical']})"),
        ("speedup 2 vs 1 worker", figures["speedup_2_vs_1"], "x"),
    ])
    return figures


def main(quick=False) -> dict:
    if quick:
        return {"overhead": overhead(members=4, t_end=1.0), "dask": scaling(n=2, t_end=1.0)}
    return {"overhead": overhead(), "dask": scaling()}


def markdown(f) -> str:
    """The section's tables and target, from main's figures."""
    o, d = f["overhead"], f["dask"]
    rows = [("`simulate()` per member", number(o["single_ns"]), "1"),
            ("`simulate()` + `response_metrics` of 5 coordinates", number(o["single_metrics_ns"]),
             ratio(o["single_metrics_ns"], o["single_ns"], "ns")),
            ("`sweep()`", number(o["sweep_ns"]), ratio(o["sweep_ns"], o["single_ns"], "ns"))]
    text = (f"Cost per member-step, {o['members']} members over {o['t_end']:g} s at dt = {o['dt']:g} s, numba, "
            "no dask; ratios to `simulate()` per member.\n\n" + table(("", "ns/member-step", "ratio"), rows)
            + f"\n\nTarget: `sweep()` <= {TARGET_SWEEP:g} x `simulate()` per member-step: "
            f"**{verdict(o['sweep_ns'] / o['single_ns'], TARGET_SWEEP)}**, {ratio(o['sweep_ns'], o['single_ns'], 'ns')}.\n")
    same = lambda w: "table identical bit for bit" if d[f"workers_{w}_identical"] else "TABLE DIFFERS"
    rows = [("here, no dask", number(d["local_s"]) + " s"),
            ("1 worker", f"{number(d['workers_1_s'])} s ({same(1)})"),
            ("2 workers", f"{number(d['workers_2_s'])} s ({same(2)})")]
    text += (f"\ndask: {d['members']} members over {d['t_end']:g} s at dt = {d['dt']:g} s, LocalCluster as "
             "`--workers` starts it, best of 2.\n\n" + table(("", "wall time"), rows)
             + f"\n\n1 worker / 2 workers: {ratio(d['workers_1_s'], d['workers_2_s'], 's')}.\n")
    return text


if __name__ == "__main__":
    raise SystemExit(section_cli(__doc__, "dask", main, markdown))
