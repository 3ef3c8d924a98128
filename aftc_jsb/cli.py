"""The ``aftc-jsb`` command line: thin wrappers over the library.

Bad input ends with one line on stderr naming the cause and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence

from aftc_jsb import __version__
from aftc_jsb.errors import AftcError

Command = Callable[[argparse.Namespace], int]


def _add_condition(p: argparse.ArgumentParser, required: bool = False) -> None:
    p.add_argument("--aircraft", default="cvf", help="aircraft profile name (default: cvf)")
    p.add_argument("--speed-kt", type=float, required=required, help="calibrated airspeed, kt")
    p.add_argument("--gamma-deg", type=float, required=required, help="flight-path angle, deg")
    p.add_argument("--altitude-ft", type=float, required=required, help="altitude above MSL, ft")
    p.add_argument("--dt", type=float, default=1.0 / 120.0, help="frame time, s (default 1/120)")


def cmd_trim(args: argparse.Namespace) -> int:
    """Trim on the glide slope and print (and optionally save) the trim point."""
    from aftc_jsb.trim import trim

    point = trim(
        args.aircraft, args.speed_kt, args.gamma_deg, args.altitude_ft, dt=args.dt, mode=args.mode
    )
    if args.out:
        point.save_json(args.out)
    print(json.dumps(point.to_dict(), indent=2))
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    """Validate a scenario and print it resolved."""
    from aftc_jsb.scenario import load_scenario

    print(json.dumps(load_scenario(args.scenario).to_dict(), indent=2))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = argparse.ArgumentParser(prog="aftc-jsb", description=__doc__)
    parser.add_argument("--version", action="version", version=f"aftc-jsb {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("trim", help="trim on a glide slope and print the trim point as JSON")
    _add_condition(p)
    p.add_argument("--mode", default="full", choices=["full", "longitudinal"])
    p.add_argument("--out", help="also write the trim point to this JSON file")
    p.set_defaults(func=cmd_trim)

    p = sub.add_parser("check", help="validate a scenario file and print it resolved")
    p.add_argument("scenario", help="shipped scenario name (e.g. paper-fig) or TOML path")
    p.set_defaults(func=cmd_check)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: run a subcommand; AftcError becomes one line and exit code 2."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except AftcError as exc:
        print(f"aftc-jsb: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("aftc-jsb: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
