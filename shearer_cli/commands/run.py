"""`shearer run`: the paper's Figure 6 case with shearer_core directly, or through an FMU.

--preset guided runs the same loads on the machine held by its traction element, --preset machine
on a shearer of real size (docs/model.md). --cutting picks runs the closed cutting loop in the core
instead (shearer_core.cutting_loop: the drums' pick loads answer their motion, docs/cutting.md), with
PickLoads.for_machine of the preset (and the machine's drums), changed by --pick NAME=VALUE; its CSV
adds the drum torques M_drum1, M_drum2, tau_arm1, tau_arm2.
--fmu [FMU] runs the CoalShearer FMU instead (a file or a build folder, default
./build/CoalShearer.fmu) with
fmpy's FMU2Slave, the loads (Eq. 8, or --input-file's trace) as an input table
at the communication points plus the table's own derivatives, the slope of its
piecewise-linear interpolant over the step ahead (shearer_host.run): the FMU
then sees the interpolant itself within each step. An FMI 3.0 FMU (no input
derivatives in FMI 3.0) gets the same interpolant through intermediate update,
set at every RK4 stage (fmpy's FMU3Slave). --hold-inputs leaves the derivatives
out (fmpy.simulate_fmu: each sample held over its step). With --fmu, --param takes every parameter
of the FMU's modelDescription: the ShearerParams fields after --preset, as the core, and the FMU's
own (rk4_max_step, default --dt; the initial state u0..phi2_dot0; external_hydraulics); without it,
the ShearerParams fields only.
"""
from __future__ import annotations

from pathlib import Path

from . import checks, outputs, parameters, trace_input


def add_arguments(parser):
    parser.add_argument("--out", default="out", help="output folder (default: out)")
    parser.add_argument("--t-end", type=float, default=30.0, help="end time, s (default 30)")
    parser.add_argument("--dt", type=float, default=1e-3, help="RK4 step, s (default 1e-3)")
    parser.add_argument("--no-plot", action="store_true", help="skip the PNG")
    parser.add_argument("--fmu", nargs="?", const="", default=None, metavar="FMU",
                        help=f"run the CoalShearer FMU instead of the core; {checks.FMU_HELP}")
    parser.add_argument("--input-file", default=None, metavar="TRACE",
                        help="loads from a trace CSV (shearer trace's formats) instead of Eq. 8")
    trace_input.add_columns(parser)
    trace_input.add_hold_end(parser, "--input-file")
    outputs.add_output_interval(parser)
    parser.add_argument("--hold-inputs", action="store_true",
                        help="with --fmu: hold each load over its step (no input derivatives)")
    parser.add_argument("--cutting", choices=CUTTING, default="auto",
                        help="the drums' loads, as CuttingLoad's load_model: auto (--input-file's trace if given, "
                             "else harmonic), harmonic (the paper's Eq. 8), trace (--input-file's), or picks "
                             "(the closed cutting loop in the core, docs/cutting.md; not with --fmu). Default: auto")
    parser.add_argument("--pick", action="append", default=[], metavar="NAME=VALUE",
                        help="with --cutting picks: change a PickLoads field (SI units, docs/cutting.md), e.g. "
                             "cutting_resistance=2e4; repeatable")
    parameters.add_arguments(parser)


CUTTING = ("auto", "harmonic", "trace", "picks")


def run(args) -> int:
    from shearer_core.simulation import SimulationError, simulate
    from shearer_host.model_exchange import ModelExchangeError
    from .summary import print_summary

    try:
        checks.time_grid(args.t_end, args.dt)
        stride = outputs.output_stride(args.output_interval, args.dt)
        fields = args.param if args.fmu is None else parameters.field_settings(args.param)
        params = parameters.params_from(args, settings=fields)
        loads = _loads(args, params)
        if args.hold_inputs and args.fmu is None:
            raise ValueError("--hold-inputs needs --fmu (the core evaluates the loads at every RK4 stage)")
        fmu_values = {}
        if args.fmu is not None:   # the FMU's own parameters too (its modelDescription's)
            fmu_values = parameters.fmu_start_values(args.param, checks.coal_shearer_fmu(args.fmu))
    except (OSError, ValueError, ModelExchangeError) as error:
        raise checks.Refused(error) from error
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    kind = "core" if args.fmu is None else "fmu"
    stem = f"{kind}_case" + ("" if args.preset == "paper" else f"_{args.preset}") + (
        "_picks" if args.cutting == "picks" else "")
    source = ("the closed cutting loop (picks)" if args.cutting == "picks" else
              "paper Figure 6 loads" if args.input_file is None else Path(args.input_file).name)
    if args.fmu is None:
        try:
            columns = simulate(params, loads, args.t_end, args.dt)
        except SimulationError as error:   # the rows before the refused state are kept, beside
            _write_columns(error.partial.columns(), out / f"{stem}_partial.csv", stride)
            what = "--cutting picks --dt" if args.cutting == "picks" else "--dt"
            raise checks.Refused(f"{what} {args.dt:g}: {error.summary}; the rows up to t = {error.partial.t[-1]:.6g} s "
                                 f"are in {out / f'{stem}_partial.csv'}", 1) from error
        _write_columns(columns.columns(), out / f"{stem}.csv", stride)
        columns, title = columns.columns(), f"shearer_core: {source}, {args.preset} preset"
    else:
        from shearer_host.refusal import FmuRefused
        try:
            columns = _run_fmu(args, params, loads, fmu_values)
        except FmuRefused as error:   # as the core's: the rows before the refused step are kept
            kept = ""
            if error.partial and len(error.partial.get("time", ())):
                _write_columns(error.partial, out / f"{stem}_partial.csv", stride)
                kept = f"; the rows up to t = {float(error.partial['time'][-1]):.6g} s are in {out / f'{stem}_partial.csv'}"
            if error.time is None:   # refused at initialization: a start value (--param, --preset), not --dt
                raise checks.Refused(f"the FMU refused its start values: {error.reason} (--param, --preset)",
                                     1) from error
            raise checks.Refused(f"--dt {args.dt:g}: the FMU refused a step: {error}{kept} (a discarded step "
                                 "is one past the model's bounds: try a smaller --dt; `shearer run` without "
                                 "--fmu names the time and coordinate)", 1) from error
        _write_columns(columns, out / f"{stem}.csv", stride)
        how = "held inputs" if args.hold_inputs else "the table's derivatives"
        title = f"CoalShearer FMU, {how}: {source}, {args.preset} preset"
    print(f"wrote {out / f'{stem}.csv'}")
    if not args.no_plot and not checks.can_plot():
        print(checks.NO_FIGURE)
    elif not args.no_plot:
        from shearer_studies.plots import plot_coordinates
        print(f"wrote {plot_coordinates(columns, out / f'{stem}.png', title)}")
    print_summary(columns, args.preset)
    return 0


def _loads(args, params):
    """The drums' loads of --cutting (with --input-file and --pick), checked before any work:
    ValueError naming the argument."""
    from shearer_core.loads import HarmonicLoads

    cutting = args.cutting
    if cutting == "auto":
        cutting = "harmonic" if args.input_file is None else "trace"
    if args.input_file is not None and cutting != "trace":
        raise ValueError(f"--cutting {cutting}: --input-file gives the loads as a trace; use --cutting trace "
                         "(or auto), or drop --input-file")
    if args.pick and cutting != "picks":
        raise ValueError(f"--pick {args.pick[0]}: needs --cutting picks (it changes the pick model)")
    if args.input_file is None:
        trace_input.from_args(args, "--input-file", None)   # refuses --columns, --hold-end without a trace
    if cutting == "harmonic":
        return HarmonicLoads()
    if cutting == "trace":
        if args.input_file is None:
            raise ValueError("--cutting trace needs --input-file TRACE (a trace CSV, shearer trace's formats)")
        return trace_input.from_args(args, "--input-file", args.input_file, args.t_end)
    if args.fmu is not None:
        raise ValueError("--cutting picks runs the closed loop in the core (shearer_core.cutting_loop); drop --fmu")
    return _pick_loads(args, params)


def _pick_loads(args, params):
    from shearer_core.cutting import PickLoads, pick_field_names
    from shearer_core.cutting_loop import check_step
    from shearer_core.params import MACHINE_DRUM

    changes = {}
    for setting in args.pick:
        name, sep, value = (part.strip() for part in setting.partition("="))
        if not sep or not value:
            raise ValueError(f"--pick needs NAME=VALUE, got {setting!r}")
        if name not in pick_field_names():
            raise ValueError(f"--pick {setting}: {name!r} is not a PickLoads field (docs/cutting.md lists them)")
        changes[name] = _number_or_text(value)
    drums = MACHINE_DRUM if args.preset == "machine" else {}   # the machine's own drums (docs/model.md)
    try:
        picks = PickLoads.for_machine(params, **{**drums, **changes})
    except (TypeError, ValueError) as error:
        raise ValueError(f"--pick {' --pick '.join(args.pick)}: {error}" if changes else str(error)) from None
    try:
        check_step(picks, args.dt)
    except ValueError as error:
        raise ValueError(f"--dt {args.dt:g}: {error}") from None
    return picks


def _number_or_text(value):
    """An integer, else a float, else the text (pick_law, seam_profile); PickLoads judges it."""
    for kind in (int, float):
        try:
            return kind(value)
        except ValueError:
            pass
    return value


def _run_fmu(args, params, loads, fmu_values) -> dict:
    from shearer_host.run import simulate_fmu

    fmu = checks.coal_shearer_fmu(args.fmu)
    print(f"running {fmu}: {'held inputs' if args.hold_inputs else 'input table with its derivatives'}")
    return simulate_fmu(params, loads, args.t_end, args.dt, fmu=fmu, input_derivatives=not args.hold_inputs,
                        extra_start_values=fmu_values)


def _write_columns(columns, path, stride):
    """The core's and the FMU's runs in one format (shearer_core.result_csv), every stride-th row."""
    from shearer_core.result_csv import write_columns
    write_columns(path, outputs.every(columns, stride))
