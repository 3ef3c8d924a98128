"""The command line in a subprocess, with the time its command took (after the imports every
command pays), for the tests of refusals that must come before any work."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

# the modules loaded before the clock starts: the CLI, the scenario parser (every command
# reads a scenario or a spec first) and, for ``campaign``, the campaign package it imports
_DRIVER = """
import os, sys, time
import aftc_jsb.cli, aftc_jsb.scenario.parse
if sys.argv[1] == "campaign":
    import aftc_jsb.experiments.campaign
t0 = time.perf_counter()
code = aftc_jsb.cli.main(sys.argv[1:])
with open(os.environ["AFTC_TEST_ELAPSED"], "w") as f:
    f.write(repr(time.perf_counter() - t0))
sys.exit(code)
"""


@dataclass
class Timed:
    """A finished CLI call: exit code, output, the command's time and the process's."""

    returncode: int
    stdout: str
    stderr: str
    command_s: float  # from main() called to main() returned (imports excluded)
    wall_s: float  # the whole subprocess, interpreter start-up included

    @property
    def lines(self) -> list[str]:
        """stderr's non-empty lines."""
        return [line for line in self.stderr.splitlines() if line.strip()]


def timed_cli(tmp: Path, *args: str, env: dict[str, str] | None = None) -> Timed:
    """``aftc-jsb ARGS`` in a subprocess (``tmp``: where the timing file goes)."""
    clock = tmp / ".elapsed"
    full_env = {**os.environ, **(env or {}), "AFTC_TEST_ELAPSED": str(clock)}
    t0 = time.perf_counter()
    res = subprocess.run(
        [sys.executable, "-c", _DRIVER, *args],
        capture_output=True,
        text=True,
        timeout=120,
        env=full_env,
    )
    wall = time.perf_counter() - t0
    command = float(clock.read_text()) if clock.is_file() else float("inf")
    clock.unlink(missing_ok=True)
    return Timed(res.returncode, res.stdout, res.stderr, command, wall)


def assert_one_line_refusal(res: Timed, needle: str, limit_s: float = 1.0) -> None:
    """Exit 2, exactly one stderr line holding ``needle``, no traceback, within ``limit_s``."""
    assert res.returncode == 2, res.stderr
    assert len(res.lines) == 1, res.stderr
    assert "Traceback" not in res.stderr
    assert needle in res.lines[0], res.lines[0]
    assert res.command_s < limit_s, f"refused after {res.command_s:.2f} s: {res.lines[0]}"
    assert res.wall_s < limit_s + 15.0, f"the process took {res.wall_s:.1f} s"
