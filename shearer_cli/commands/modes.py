"""`shearer modes`: static equilibrium, natural frequencies, damping ratios, mode shapes.

Under constant drum loads (default: the paper's static loads F_i0 = 800 N)
and without load, plus the walking units' swing mode against the load scale.
With --out, also writes modes.md and the figures modes.png,
modes_unloaded.png and walking_mode.png.

With --fmu FILE: the equilibrium and modes of any FMI 2.0 or 3.0 Model Exchange FMU instead
(`shearer_studies.fmu_modes`), from its own state derivatives: its start values, or
--set NAME=VALUE for its parameters and inputs, and for a CoalShearer FMU --preset,
--param and --loads as above; Newton from its start state or --state.
"""
from __future__ import annotations

import math
from pathlib import Path

from . import checks, parameters

SHAPE_HEADER = ("u", "w", "θ·L/2", "φ1·L1", "φ2·L2")
DEFAULT_LOADS = "800,800,800,800"


def _floats(text, count=None, option=None):
    """Comma-separated numbers; ValueError naming the option (and how many it takes)."""
    how = f"{count} comma-separated numbers" if count else "comma-separated numbers"
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = None
    if values is None or (count is not None and len(values) != count):
        raise ValueError(f"{option + ': ' if option else ''}expected {how}, got {text!r}")
    return values


def add_arguments(parser):
    parser.add_argument("--loads", default=None,
                        help="constant drum loads f1,f2,f3,f4 in N (default: the paper's F_i0 = 800)")
    parser.add_argument("--scales", default="0,0.05,0.25,0.5,1,2",
                        help="load scales for the walking-mode table (default 0,0.05,0.25,0.5,1,2)")
    parameters.add_arguments(parser)
    parser.add_argument("--out", help="folder for modes.md and the figures (optional)")
    fmu = parser.add_argument_group("any Model Exchange FMU")
    fmu.add_argument("--fmu", metavar="FILE", help="an FMI 2.0 or 3.0 FMU with ModelExchange: its equilibrium and modes")
    fmu.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                     help="with --fmu: start value of one of its parameters or inputs (held), by its name; "
                          "repeatable")
    fmu.add_argument("--state", metavar="X1,X2,...",
                     help="with --fmu: Newton's start, one value per continuous state in the FMU's order "
                          "(default: its start state)")
    fmu.add_argument("--derivatives", choices=("auto", "directional", "differences"), default="auto",
                     help="with --fmu: the Jacobian by fmi2/fmi3GetDirectionalDerivative, by central "
                          "differences of the state derivatives (fmi2GetDerivatives, "
                          "fmi3GetContinuousStateDerivatives), or auto (the first if the FMU "
                          "declares providesDirectionalDerivative)")


def run(args) -> int:
    if args.fmu:
        return _run_fmu(args)
    try:
        loads, scales = _floats(args.loads or DEFAULT_LOADS, 4, "--loads"), _floats(args.scales, None, "--scales")
        params = parameters.params_from(args)
    except ValueError as error:
        raise checks.Refused(error) from error
    lines = []
    for title, f in ((f"Under loads f = {loads} N", loads), ("Without load", (0.0,) * 4)):
        lines += _section(params, f, title)
    lines += _walking_table(params, loads, scales)
    text = "\n".join(lines)
    print(text)
    if args.out:
        for path in _write(params, loads, scales, Path(args.out), text):
            print(f"wrote {path}")
    return 0


def _section(params, f, title) -> list:
    from shearer_studies.analysis import find_equilibria

    report = find_equilibria(params, f)
    lines = [f"## {title}", "", f"Static equilibrium: {report.message}.", ""]
    if not report.found:
        return lines
    lines += ["| # | u (m) | w (m) | θ (rad) | φ1 (rad) | φ2 (rad) | max abs(qdd) | stable | isolated "
              "| walking-unit tilts (deg) | admissible |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for i, (q, res, stab, iso, tilt, ok) in enumerate(zip(report.solutions, report.residuals, report.stable,
                                                          report.isolated, report.tilts, report.admissible),
                                                      start=1):
        cells = [f"{v:.6g}" if abs(v) > 1e-12 else "0" for v in q]   # round-off shown as 0
        cells += [f"{res:.1e}", "yes" if stab else "no", "yes" if iso else "no",
                  " / ".join(f"{math.degrees(a):.3g}" for a in tilt),
                  "yes" if ok else "no (a unit past the horizontal)"]
        lines.append(f"| {i} | " + " | ".join(cells) + " |")
    lines += ["", "Modes about equilibrium #1 (shape: equivalent displacements, largest = 1):", ""]
    return lines + _mode_table(params, report.q, f) + [""]


def _mode_table(params, q, f) -> list:
    from shearer_studies.analysis import levers, linearize, modes

    lin = linearize(params, q, f)
    lines = _mode_rows(modes(lin, params), levers(params), SHAPE_HEADER)
    lines.append(f"\n(finite-difference error estimate of the Jacobian: {lin.error:.1e} relative)")
    return lines


def _mode_rows(found, lever, header) -> list:
    lines = ["| kind | ω_n (rad/s) | f (Hz) | ζ | σ = -Re λ (1/s) | 5 % decay (s) | dominant | "
             + " | ".join(header) + " |", "|---|---|---|---|---|---|---|" + "---|" * len(header)]
    for mode in found:
        shape = mode.shape.real * lever
        sigma = -mode.eigenvalue.real
        zeta = "-" if mode.kind == "zero" else f"{mode.zeta:.4g}"
        decay = f"{math.log(20.0) / sigma:.4g}" if mode.kind != "zero" and sigma > 0 else "-"
        lines.append(f"| {mode.kind} | {mode.omega_n:.4g} | {mode.frequency_hz:.4g} | {zeta} | {sigma:.4g} | "
                     f"{decay} | {mode.dominant} | " + " | ".join(f"{v:+.3f}" for v in shape) + " |")
    return lines


# -- --fmu: any Model Exchange FMU ----------------------------------------------------------

def _fmu_values(args, names) -> dict:
    """Start values for the FMU: a CoalShearer's preset, --param and --loads, then --set."""
    from shearer_core.model import LOADS
    from shearer_core.params import field_names

    values = {}
    shearer = set(field_names()) | set(LOADS) <= names
    if shearer:
        params = parameters.params_from(args)
        values.update(params.as_dict())
        values.update(zip(LOADS, _floats(args.loads or DEFAULT_LOADS, 4, "--loads")))
    elif args.preset != "paper" or args.param or args.loads:   # the paper's preset is the default
        raise ValueError(f"{args.fmu} is not a CoalShearer (it lacks the parameters and loads f1..f4): "
                         "give its variables with --set NAME=VALUE")
    for setting in args.set:
        name, value = parameters.split_setting(setting, "--set")
        values[name] = value
    return values


def _run_fmu(args) -> int:
    from shearer_host.model_exchange import ModelExchange, ModelExchangeError, variable_names
    from shearer_studies.fmu_modes import fmu_modes

    try:
        checks.existing_file("--fmu", args.fmu, "give a built FMI 2.0 or 3.0 FMU with ModelExchange")
        values = _fmu_values(args, variable_names(args.fmu))
        start = _floats(args.state, None, "--state") if args.state else None
        with ModelExchange(args.fmu, values) as model:
            result = fmu_modes(model, start, method=args.derivatives, levers=_fmu_levers(model))
            text = "\n".join(_fmu_report(args.fmu, model, result))
    except (OSError, ValueError, ModelExchangeError) as error:
        raise checks.Refused(error) from error
    print(text)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "modes.md").write_text(f"# Equilibrium and modes of {Path(args.fmu).name} (shearer modes --fmu)"
                                      "\n\n" + text + "\n")
        print(f"wrote {out / 'modes.md'}")
    return 0


def _fmu_levers(model) -> dict | None:
    """A CoalShearer FMU's coordinates get `shearer modes`' levers (1, 1, L/2, L1, L2)."""
    from shearer_core.model import COORDINATES
    from shearer_core.params import ShearerParams, field_names
    from shearer_studies.analysis import levers

    if not set(COORDINATES) <= set(model.names) or not set(field_names()) <= set(model.variables):
        return None
    params = ShearerParams(**dict(zip(field_names(), model.get_real(field_names()))))
    return dict(zip(COORDINATES, levers(params)))


def _fmu_report(path, model, result) -> list:
    lin, eq = result.linearization, result.equilibrium
    derivatives = model.call("GetContinuousStateDerivatives" if model.fmi3 else "GetDerivatives")
    how = (model.call("GetDirectionalDerivative") if lin.method == "directional" else
           f"central differences through {model.call('SetContinuousStates')}/{derivatives} (error estimate "
           f"{lin.error:.1e} of max |A|)")
    lines = [f"## Modes of {Path(path).name} (FMI {model.description.fmiVersion} Model Exchange; "
             f"A = dx'/dx by {how})", "",
             f"Equilibrium: {eq.message}.", "",
             "| state | " + " | ".join(model.names) + " |", "|---|" + "---|" * len(model.names),
             "| value | " + " | ".join(f"{v:.6g}" if abs(v) > 1e-12 else "0" for v in eq.x) + " |", ""]
    if result.pairs:
        pairs = ", ".join(f"{model.names[p]}' = {model.names[r]}" for p, r in result.pairs)
        lines += [f"Positions and rates: {pairs}. Shapes: the positions' part, largest "
                  "lever-weighted component = 1.", ""]
    else:
        lines += ["No state is another's rate (a first-order system): shapes over all states.", ""]
    header = [name if lever == 1.0 else f"{name}·{lever:.4g}" for name, lever in zip(result.shape_names,
                                                                                       result.levers)]
    return lines + _mode_rows(result.modes, result.levers, header)


def _walking_table(params, loads, scales) -> list:
    from shearer_studies.analysis import pendulum_frequency, walking_mode_vs_load

    lines = ["## Walking-unit swing mode against the load scale s (loads = s × f)", "",
             "| s | equilibrium | slowest mode | ω_n (rad/s) | ζ | pendulum estimate (rad/s) |",
             "|---|---|---|---|---|---|"]
    for scale, report, mode in walking_mode_vs_load(params, loads, scales):
        estimate = pendulum_frequency(params, [scale * v for v in loads])
        if mode is None:
            lines.append(f"| {scale:g} | {report.message} | - | - | - | {estimate:.4g} |")
            continue
        zeta = "-" if mode.kind == "zero" else f"{mode.zeta:.3g}"
        lines.append(f"| {scale:g} | {report.message} | {mode.kind} | {mode.omega_n:.4g} | {zeta} | "
                     f"{estimate:.4g} |")
    return lines


def _write(params, loads, scales, out, text) -> list:
    from shearer_studies.analysis import (find_equilibria, levers, linearize, modes, pendulum_frequency,
                            walking_mode_vs_load)
    from shearer_studies.paper_figures import figure_modes, figure_walking_mode

    out.mkdir(parents=True, exist_ok=True)
    (out / "modes.md").write_text("# Equilibrium and modes (shearer modes)\n\n" + text + "\n")
    paths = [out / "modes.md"]
    for name, f, title in (("modes.png", loads, f"Mode shapes under loads {loads} N"),
                           ("modes_unloaded.png", (0.0,) * 4, "Mode shapes without load (q = 0)")):
        report = find_equilibria(params, f)
        if report.found:
            paths.append(figure_modes(modes(linearize(params, report.q, f), params), levers(params),
                                      out / name, title))
    rows = [(s, m) for s, _, m in walking_mode_vs_load(params, loads, scales) if m is not None]
    paths.append(figure_walking_mode([s for s, _ in rows], [m.omega_n for _, m in rows],
                                     [pendulum_frequency(params, [s * v for v in loads]) for s, _ in rows],
                                     out / "walking_mode.png", f"{loads} N"))
    return paths
