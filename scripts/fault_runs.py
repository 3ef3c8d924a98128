"""Run several scenarios headless on both plants and print one line of figures per plant.

    python scripts/fault_runs.py [SCENARIO ...] [--out DIR] [--plant both|6dof|linear]

Without scenarios it runs every shipped one. Each run writes log.parquet, summary.json and
Figures 1-3 into DIR/<scenario>/ (aftc_jsb.runner.run_and_save); the table goes to stdout
and DIR/fault_runs.md.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from aftc_jsb.analysis.run_files import run_and_save
from aftc_jsb.atomic import write_text_atomic
from aftc_jsb.errors import AftcError
from aftc_jsb.scenario.parse import load_scenario, shipped_scenarios

HEADER = (
    "| scenario | plant | termination | converged | max after fault (dv, dalpha, dh) "
    "| final (dv, dalpha, dh) | k5_hat max | saturated (de, dc, dp) | TV/s of u (de, dc, dp) |"
)


def row(name: str, plant: str, s: dict) -> str:
    """One Markdown table row of a plant summary."""
    st, inp = s["states"], s["inputs"]

    def f(v: float | None) -> str:
        return "-" if v is None else f"{v:.3g}"

    peaks = ", ".join(f(st[k]["max_after_fault"]) for k in ("dv", "dalpha", "dh"))
    finals = ", ".join(f(st[k]["final"]) for k in ("dv", "dalpha", "dh"))
    sat = ", ".join(
        f"{inp[k]['saturated_fraction']:.0%}" if k in inp else "-" for k in ("de", "dc", "dp")
    )
    tv = ", ".join(
        f(inp[k]["total_variation_per_s"]) if k in inp else "-" for k in ("de", "dc", "dp")
    )
    return (
        f"| {name} | {plant} | {s['termination']} | {s['converged']} | {peaks} | {finals} "
        f"| {f(s['k5_hat']['max'])} | {sat} | {tv} |"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("scenarios", nargs="*")
    parser.add_argument("--out", default="out/fault_runs")
    parser.add_argument("--plant", default="both", choices=["both", "6dof", "linear"])
    args = parser.parse_args(argv)
    lines = [HEADER, HEADER_RULE]
    try:
        for name in args.scenarios or shipped_scenarios():
            _, paths = run_and_save(load_scenario(name), Path(args.out) / name, plant=args.plant)
            summary = json.loads(paths["summary"].read_text())
            for plant, s in summary["plants"].items():
                lines.append(row(name, plant, s))
                print(lines[-1], flush=True)
    except AftcError as exc:
        print(f"fault_runs: error: {exc}", file=sys.stderr)
        return 2
    write_text_atomic(Path(args.out) / "fault_runs.md", "\n".join(lines) + "\n")
    return 0


HEADER_RULE = "|" + "---|" * (HEADER.count("|") - 1)

if __name__ == "__main__":
    sys.exit(main())
