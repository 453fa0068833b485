"""`shearer run`: the paper's Figure 6 case with shearer_core directly (no FMU)."""
from __future__ import annotations

from pathlib import Path


def add_arguments(parser):
    parser.add_argument("--out", default="out", help="output folder (default: out)")
    parser.add_argument("--t-end", type=float, default=30.0, help="end time, s (default 30)")
    parser.add_argument("--dt", type=float, default=1e-3, help="RK4 step, s (default 1e-3)")
    parser.add_argument("--no-plot", action="store_true", help="skip the PNG")


def run(args) -> int:
    from shearer_core.loads import HarmonicLoads
    from shearer_core.params import ShearerParams
    from shearer_core.simulation import simulate
    from .summary import print_summary

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    result = simulate(ShearerParams(), HarmonicLoads(), args.t_end, args.dt)
    result.to_csv(out / "core_case.csv")
    print(f"wrote {out / 'core_case.csv'}")
    if not args.no_plot:
        from shearer_studies.plots import plot_coordinates
        print(f"wrote {plot_coordinates(result.columns(), out / 'core_case.png', 'shearer_core: paper Figure 6 case')}")
    print_summary(result.columns())
    return 0
