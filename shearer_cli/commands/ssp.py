"""`shearer ssp`: write the project's SSP systems from built FMUs (see shearer_host.ssp)."""
from __future__ import annotations


def add_arguments(parser):
    parser.add_argument("--fmus", default=None, help="folder with the built FMUs (default build/)")
    parser.add_argument("--out", default=None, help="output folder (default build/)")


def run(args) -> int:
    from shearer_host.ssp import BUILD, build_all

    for path in build_all(args.out or BUILD, args.fmus or BUILD):
        print(f"wrote {path}")
    return 0
