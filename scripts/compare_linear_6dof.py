#!/usr/bin/env python
"""Sweep x(0) amplitude on a scenario and report where the linear reference parts from the 6-DOF.

Example::

    python scripts/compare_linear_6dof.py paper-fig-slow --scale 0.25,0.5,1,2,4 --out out/cmp

The same as ``aftc-jsb compare`` (aftc_jsb.experiments.compare.compare); bad input ends with one
line on stderr and exit code 2.
"""

from __future__ import annotations

import sys

from aftc_jsb.cli import main

if __name__ == "__main__":
    sys.exit(main(["compare", *sys.argv[1:]]))
