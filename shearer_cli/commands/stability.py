"""`shearer stability`: the boundary of self-excited (regenerative) cutting vibration.

The critical cutting_resistance A (N/m) at the drum speed (shearer_studies.stability: D-subdivision
of the exact linearization at the loaded equilibrium, with the pass period's delay), and where the
operating A sits against it. --preset/--param choose the machine, --pick NAME=VALUE the cutting
(PickLoads fields, SI units; the machine preset takes its MACHINE_DRUM first). --json prints one
JSON object {"param": ..., "critical": ..., ...}. The drives' reaction torques act on the arms, as in
the closed loop; --no-arm-torques leaves them out (the loop of simulate_cutting(..., arm_torques=False)).
--speeds LOW,HIGH,N and --out DIR also write the stability chart over drum speed (stability_chart.png
and .csv).
"""
from __future__ import annotations

import json
from pathlib import Path

from . import checks, parameters


def add_arguments(parser):
    parameters.add_arguments(parser)
    parser.add_argument("--pick", action="append", default=[], metavar="NAME=VALUE",
                        help="change a PickLoads field (e.g. drum_speed=2.5, lines=8), SI units; repeatable")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    parser.add_argument("--no-arm-torques", dest="arm_torques", action="store_false",
                        help="leave the drives' reaction torques out of the loop (the cutting spec's prototype)")
    parser.add_argument("--speeds", default=None, metavar="LOW,HIGH,N",
                        help="with --out: the chart's N drum speeds from LOW to HIGH (rad/s)")
    parser.add_argument("--out", default=None, help="folder for the stability chart (with --speeds)")


def _pick_changes(settings) -> dict:
    """--pick NAME=VALUE strings -> {name: number or text}; PickLoads checks the values by name."""
    out = {}
    for setting in settings:
        name, sep, value = setting.partition("=")
        if not sep or not name.strip():
            raise ValueError(f"--pick needs NAME=VALUE, got {setting!r}")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            out[name.strip()] = value.strip()      # pick_law, seam_profile
    return out


def _speeds(text):
    try:
        low, high, count = (float(v) for v in text.split(","))
        if not (0 < low < high and count >= 2 and count == int(count)):
            raise ValueError
    except ValueError:
        raise ValueError(f"--speeds needs LOW,HIGH,N with 0 < LOW < HIGH (rad/s) and a whole N >= 2, "
                         f"got {text!r}") from None
    return low, high, int(count)


def run(args) -> int:
    from shearer_studies import stability

    try:
        params = parameters.params_from(args)
        picks = stability.picks_for(args.preset, params, **_pick_changes(args.pick))
        speeds = _speeds(args.speeds) if args.speeds else None
        if (speeds is None) != (args.out is None):
            raise ValueError("--speeds and --out go together (the chart's drum speeds and its folder)")
    except (TypeError, ValueError) as error:
        raise checks.Refused(error) from error
    result = stability.verdict(params, picks, arm_torques=args.arm_torques)
    if args.json:
        print(json.dumps(result))
    else:
        print(stability.verdict_text(result))
    if speeds is not None:
        import numpy as np

        from shearer_studies.stability_plots import plot_chart, write_chart
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        points = stability.stability_chart(params, picks, np.linspace(*speeds), arm_torques=args.arm_torques)
        print(f"wrote {write_chart(points, out / 'stability_chart.csv')}")
        title = f"Regenerative stability boundary, {args.preset} preset"
        operating = (picks.drum_speed, picks.cutting_resistance)
        print(f"wrote {plot_chart(points, out / 'stability_chart.png', title, operating)}")
    return 0
