"""The carrier approaches under the laws of the adaptation table, one landing table.

    python scripts/carrier_approaches.py [--out docs/carrier_approaches.md]

Scenarios: carrier-nominal (calm), carrier-airwake (MIL-F-8785C wake over a moving deck),
carrier-paper-faults (the paper's faults at the groove start). Laws: the variants of
``scripts/adaptation_table.py`` (fixed LQR; the paper's law at r4 = r5 = 1e-3; at the
paper's 20; at 20 with every guard), each a named variant of the shipped file's law section,
everything else unchanged. Columns: the landing's outcome and reason, touchdown from the
ramp, sink rate, hook-to-ramp clearance, glide-slope error RMS over the last 15 s; and the
linear reference's landing (its states mapped onto the deck, carrier.approach).
"""

from __future__ import annotations

import argparse
import sys

sys.path.insert(0, __file__.rsplit("/", 1)[0])  # scripts/ beside this file

from adaptation_table import LAWS, variant

from aftc_jsb.atomic import write_text_atomic
from aftc_jsb.errors import AftcError
from aftc_jsb.loop.runner import run

SCENARIOS = ("carrier-nominal", "carrier-airwake", "carrier-paper-faults")
HEADER = (
    "| scenario | law | outcome | touchdown from ramp, ft | sink, ft/s | ramp clearance, ft "
    "| glide-slope RMS 15 s, ft | 6-DOF termination | linear reference: outcome, touchdown, "
    "ft |\n|---|---|---|---|---|---|---|---|---|"
)


def _fmt(value: float | None, digits: int = 1) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def row(name: str, label: str) -> str:
    """One approach."""
    res = run(variant(name, LAWS[label]), plant="both")
    L, lin = res.landing or {}, res.landing_linear or {}
    cells = (
        name, label, L.get("outcome", "-"), _fmt(L.get("touchdown_from_ramp_ft")),
        _fmt(L.get("sink_rate_fps"), 2), _fmt(L.get("hook_ramp_clearance_ft")),
        _fmt(L.get("glide_slope_rms_last_15s_ft"), 2), res.terminations["6dof"],
        f"{lin.get('outcome', '-')}, {_fmt(lin.get('touchdown_from_ramp_ft'))}",
    )  # fmt: skip
    return "| " + " | ".join(str(c) for c in cells) + " |"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, help="also write the table (markdown) here")
    args = parser.parse_args(argv)
    lines = [HEADER]
    for name in SCENARIOS:
        for label in LAWS:
            lines.append(row(name, label))
            print(lines[-1], flush=True)
    if args.out:
        write_text_atomic(args.out, "\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except AftcError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
