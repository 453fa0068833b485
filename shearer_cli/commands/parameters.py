"""`--preset` and `--param`, shared by every subcommand that takes model parameters."""
from __future__ import annotations

from shearer_core.params import PRESETS   # stdlib only: cheap at parse time


def add_arguments(parser, default_preset="paper"):
    parser.add_argument("--preset", choices=tuple(PRESETS), default=default_preset,
                        help="parameter set: paper (the paper's Figure 6 case) or guided (plus the "
                             f"traction element k5 = k6 = 1e8 N/m, c5 = c6 = 2e5 N.s/m); default {default_preset}")
    parser.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                        help="change a ShearerParams field after the preset (SI units, angles in rad); "
                             "repeatable")


def changes(settings) -> dict:
    """NAME=VALUE strings -> {name: float}; ValueError names the bad setting."""
    out = {}
    for setting in settings:
        name, sep, value = setting.partition("=")
        try:
            if not sep:
                raise ValueError
            out[name.strip()] = float(value)
        except ValueError:
            raise ValueError(f"--param needs NAME=VALUE with a number, got {setting!r}") from None
    return out


def params_from(args, preset=None):
    """The ShearerParams of --preset (or `preset`, e.g. a sweep spec's), then each --param."""
    from shearer_core.params import ShearerParams

    return ShearerParams.preset(preset or args.preset, **changes(args.param))
