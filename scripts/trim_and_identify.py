"""Trim on the glide slope, linearise, excite and log, identify; write a model bundle.

    python scripts/trim_and_identify.py [--aircraft cvf] [--speed-kt 140] [--gamma-deg -3.5]
        [--altitude-ft 2500] [--duration 120] [--seed 0] --out DIR

The same as ``aftc-jsb identify``; a thin wrapper over aftc_jsb.pipeline.trim_and_identify.
"""

from __future__ import annotations

import sys

from aftc_jsb.cli import main

if __name__ == "__main__":
    sys.exit(main(["identify", *sys.argv[1:]]))
