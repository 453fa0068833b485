"""`--preset` and `--param`, shared by every subcommand that takes model parameters."""
from __future__ import annotations

from pathlib import Path

from shearer_core.params import PRESETS, UNITS, ShearerParams   # stdlib only: cheap at parse time


LISTED = 6   # a preset that changes more fields than this is summed up, not listed, in --help


def _described(name) -> str:
    fields = PRESETS[name]
    if len(fields) > LISTED:
        params = ShearerParams.preset(name)
        mass = params.rho * params.L * params.H + params.m1 + params.m2
        return (f"{name} (a shearer of real size, {mass / 1000:g} t: {len(fields)} fields changed from the "
                "paper's, each sourced in docs/model.md, The machine preset)")
    changes = ", ".join(f"{field} = {value:g} {UNITS[field]}" for field, value in fields.items())
    return f"{name} (the paper's Figure 6 case{', plus ' + changes if changes else ''})"


def add_arguments(parser, default_preset="paper"):
    default = "the spec's preset, else paper" if default_preset is None else default_preset
    parser.add_argument("--preset", choices=tuple(PRESETS), default=default_preset,
                        help="parameter set: " + "; ".join(_described(name) for name in PRESETS)
                             + f". Default: {default}")
    parser.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                        help="change a ShearerParams field after the preset (SI units, angles in rad); "
                             "with run --fmu, any parameter of the FMU (also rk4_max_step, the initial state "
                             "u0..phi2_dot0, external_hydraulics); repeatable")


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


def params_from(args, preset=None, settings=None):
    """The ShearerParams of --preset (or `preset`, e.g. a sweep spec's), then each --param (or
    `settings`: the --param strings that name ShearerParams fields, as `fmu_start_values` leaves)."""
    settings = args.param if settings is None else settings
    values = changes(settings)
    try:
        return ShearerParams.preset(preset or args.preset, **values)
    except (TypeError, ValueError) as error:
        said = f"--param {' --param '.join(settings)}: {error}" if values else str(error)
        only = sorted(set(values) & set(fmu_only_parameters()))
        if only:   # a parameter of the FMU that the core has not: say where it goes
            said += f" ({', '.join(only)}: the FMU's own, which `run --fmu` takes)"
        raise ValueError(said) from None


def fmu_only_parameters() -> tuple:
    """The CoalShearer FMU's parameters that are no ShearerParams field: the initial state
    (u0 .. phi2_dot0), rk4_max_step and external_hydraulics (shearer_core.interface)."""
    from shearer_core.interface import PARAMETERS
    from shearer_core.params import field_names

    return tuple(v.name for v in PARAMETERS if v.name not in field_names())


def split_setting(setting, option="--param") -> tuple:
    """(name, value text) of a NAME=VALUE string, both stripped; ValueError names the option."""
    name, sep, value = setting.partition("=")
    if not sep or not name.strip():
        raise ValueError(f"{option} needs NAME=VALUE, got {setting!r}")
    return name.strip(), value.strip()


def field_settings(settings) -> list:
    """The --param strings that name ShearerParams fields (`run --fmu`: the preset's changes)."""
    from shearer_core.params import field_names

    return [setting for setting in settings if split_setting(setting)[0] in field_names()]


def fmu_start_values(settings, fmu) -> dict:
    """`run --fmu`'s --param: every parameter the FMU's modelDescription declares. The
    ShearerParams fields go through the preset (`field_settings`, `params_from`); this returns
    name -> value, typed as declared, of the FMU's other parameters (rk4_max_step, the initial
    state, external_hydraulics). ValueError, one line: the names the FMU has no parameter of."""
    from shearer_core.params import field_names
    from shearer_host.model_exchange import parameters, typed_value

    declared = parameters(fmu)
    others, unknown = {}, []
    for setting in settings:
        name, value = split_setting(setting)
        if name in field_names():
            continue
        if name not in declared:
            unknown.append(name)
            continue
        try:
            others[name] = typed_value(declared[name], value)
        except ValueError as error:
            raise ValueError(f"--param {setting}: {error}") from None
    if unknown:
        raise ValueError(f"--param {', '.join(unknown)}: {Path(fmu).name} has no such parameter (its "
                         f"parameters: {', '.join(declared)})")
    return others
