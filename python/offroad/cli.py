"""The ``offroad`` command line."""
from __future__ import annotations

import argparse
import json
import sys
from typing import List, Optional

__all__ = ["main"]

EXIT_OK, EXIT_BAD_INPUT = 0, 2


def _demo(args: argparse.Namespace) -> int:
    from .demo import CONDITIONS, DEMO_GOALS, DEMO_START, format_route_table, run_demo

    result = run_demo(args.dem)
    if args.json:
        print(json.dumps(result, indent=1))
        return EXIT_OK
    limits = ", ".join(f"{k} {v['deg']:.2f} deg" for k, v in result["slope_limits"].items())
    print(f"offroad demo: {result['dem']} ({result['crs']}, {result['shape'][0]} x {result['shape'][1]} cells, "
          f"{result['cell_size_m'][0]:g} x {result['cell_size_m'][1]:g} m)")
    print(f"start {DEMO_START}, goals " + ", ".join(f"{k} {v}" for k, v in DEMO_GOALS.items()) + f"; limits {limits}")
    print()
    print(format_route_table(result))
    total = sum(result["solve_seconds"].values())
    print(f"\n{len(result['routes'])} value-iteration solves in {total:.3f} s")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="offroad", description="Data-driven route planning for off-road driving (Rastgoftar et al., ACC 2018)."
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"offroad {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    demo = sub.add_parser("demo", help="plan the paper's routes on the embedded real DEM and print the table",
                          description="Plan routes from one start to three goals under dry and wet slope limits "
                                      "on the embedded 1 m LiDAR DEM, and print the paper's Table I for them.")
    demo.add_argument("--dem", default=None, help="another projected DEM (GeoTIFF) to run on (default: embedded)")
    demo.add_argument("--json", action="store_true", help="print the results as JSON")
    demo.set_defaults(func=_demo)
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    try:
        return args.func(args)
    except (ValueError, OSError) as exc:
        print(f"offroad {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
