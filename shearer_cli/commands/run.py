"""`shearer run`: the paper's Figure 6 case with shearer_core directly (no FMU).

--preset guided runs the same loads on the machine held by its traction element.
"""
from __future__ import annotations

import sys
from pathlib import Path

from . import parameters


def add_arguments(parser):
    parser.add_argument("--out", default="out", help="output folder (default: out)")
    parser.add_argument("--t-end", type=float, default=30.0, help="end time, s (default 30)")
    parser.add_argument("--dt", type=float, default=1e-3, help="RK4 step, s (default 1e-3)")
    parser.add_argument("--no-plot", action="store_true", help="skip the PNG")
    parameters.add_arguments(parser)


def run(args) -> int:
    from shearer_core.loads import HarmonicLoads
    from shearer_core.simulation import simulate
    from .summary import print_summary

    try:
        params = parameters.params_from(args)
    except ValueError as error:
        print(f"shearer run: {error}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = "core_case" if args.preset == "paper" else f"core_case_{args.preset}"
    result = simulate(params, HarmonicLoads(), args.t_end, args.dt)
    result.to_csv(out / f"{stem}.csv")
    print(f"wrote {out / f'{stem}.csv'}")
    if not args.no_plot:
        from shearer_studies.plots import plot_coordinates
        title = f"shearer_core: paper Figure 6 loads, {args.preset} preset"
        print(f"wrote {plot_coordinates(result.columns(), out / f'{stem}.png', title)}")
    print_summary(result.columns())
    return 0
