#!/usr/bin/env python
"""Sweep x(0) amplitude on a scenario and report where the linear reference parts from the 6-DOF.

Example::

    python scripts/compare_linear_6dof.py paper-fig-slow --scale 0.25,0.5,1,2,4 --out out/cmp

A thin wrapper over :func:`aftc_jsb.compare.compare`; bad input ends with one line on stderr
and exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from aftc_jsb.compare import DEFAULT_SCALES, THRESHOLD, compare
from aftc_jsb.errors import AftcError


def _numbers(text: str, name: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise AftcError(f"{name} must be comma-separated numbers, got {text!r}") from None


def main(argv: Sequence[str] | None = None) -> int:
    """Parse the arguments, run the comparison, print the envelopes and the report path."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scenario", help="shipped scenario name or path to a TOML file")
    p.add_argument(
        "--scale",
        default=",".join(f"{a:g}" for a in DEFAULT_SCALES),
        help="x(0) scales a (x0 -> a x0), comma-separated (default %(default)s)",
    )
    p.add_argument(
        "--fault-scale",
        default=None,
        help="fault severity factors, comma-separated (default: the scenario's faults as they are)",
    )
    p.add_argument("--out", required=True, help="output folder (report.md, tables, figures)")
    p.add_argument(
        "--model",
        default="identified",
        choices=("identified", "jacobian", "both"),
        help="linear model(s) of the reference plant (default identified)",
    )
    p.add_argument(
        "--faults-only", action="store_true", help="do not also run with the faults removed"
    )
    p.add_argument("--duration", type=float, default=None, help="override duration_s, s")
    p.add_argument(
        "--threshold", type=float, default=THRESHOLD, help="validity threshold (default 0.1)"
    )
    p.add_argument("--no-drift-baseline", action="store_true", help="skip the x(0) = 0 runs")
    p.add_argument("--no-figures", action="store_true", help="tables and report only")
    args = p.parse_args(argv)
    try:
        result = compare(
            args.scenario,
            scales=_numbers(args.scale, "--scale"),
            fault_scales=(
                None if args.fault_scale is None else _numbers(args.fault_scale, "--fault-scale")
            ),
            out=args.out,
            plant_models=args.model,
            with_and_without_faults=not args.faults_only,
            overrides=None if args.duration is None else {"duration_s": args.duration},
            drift_baseline=not args.no_drift_baseline,
            threshold=args.threshold,
            figures=not args.no_figures,
        )
    except AftcError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for (model, faults), env in result.envelopes.items():
        env_r = result.envelopes_drift_removed.get((model, faults))
        print(
            f"{model:10s} {faults:12s} validity envelope (largest x(0) scale within "
            f"{100 * result.threshold:g} % on every state): raw {env if env else 'none'}, "
            f"drift removed {env_r if env_r else 'none'}"
        )
    print(f"report: {result.paths['report']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
