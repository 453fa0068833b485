"""Drive the CoalShearer FMU from a recorded load trace with fmpy.

    .venv/bin/python examples/run_recorded_trace.py [TRACE.csv] [--stop-time 30]

The trace is fmpy's CSV input format (columns time, f1, f2, f3, f4 in N);
fmpy interpolates it linearly at each communication point and the FMU holds
that value over the step. The same run from the shell:

    fmpy simulate build/CoalShearer.fmu --input-file examples/traces/cutting_load_trace.csv \\
        --output-interval 0.001 --stop-time 30 --output-file out/trace_case.csv
"""
import argparse
from pathlib import Path

import fmpy
from fmpy.util import read_csv, write_csv

from shearer_studies.plots import plot_coordinates

HERE = Path(__file__).parent
ROOT = HERE.parent


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trace", nargs="?", default=HERE / "traces" / "cutting_load_trace.csv")
    parser.add_argument("--fmu", default=ROOT / "build" / "CoalShearer.fmu")
    parser.add_argument("--stop-time", type=float, default=30.0)
    parser.add_argument("--out", default=ROOT / "out")
    args = parser.parse_args()

    loads = read_csv(str(args.trace))          # structured array: time, f1..f4
    result = fmpy.simulate_fmu(str(args.fmu), stop_time=args.stop_time, output_interval=1e-3,
                               input=loads, start_values={"rk4_max_step": 1e-3})
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(str(out / "trace_case.csv"), result)
    columns = {name: result[name] for name in result.dtype.names}
    plot_coordinates(columns, out / "trace_case.png", f"CoalShearer driven by {Path(args.trace).name}")
    print(f"wrote {out / 'trace_case.csv'} and {out / 'trace_case.png'}; "
          f"u at t = {result['time'][-1]:g} s: {result['u'][-1]:.6g} m")


if __name__ == "__main__":
    main()
