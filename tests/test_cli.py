"""The command line: JSON on stdout, one-line errors with exit code 2, nothing half-written."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "aftc_jsb.cli", *args], capture_output=True, text=True, timeout=120
    )


def test_trim_prints_json_and_writes_the_file(tmp_path) -> None:
    out = tmp_path / "trim.json"
    res = run_cli(
        "trim",
        "--speed-kt",
        "140",
        "--gamma-deg",
        "-3.5",
        "--altitude-ft",
        "1000",
        "--out",
        str(out),
    )
    assert res.returncode == 0, res.stderr
    printed = json.loads(res.stdout)
    assert printed["aircraft"] == "cvf"
    assert json.loads(out.read_text()) == printed


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("trim", "--aircraft", "nope"), "unknown aircraft 'nope'"),
        (("trim", "--speed-kt", "90"), "cannot trim cvf at 90 kt"),
        (("trim", "--gamma-deg", "nan"), "gamma_deg must be finite"),
    ],
)
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, args, needle) -> None:
    out = tmp_path / "trim.json"
    res = run_cli(*args, "--out", str(out))
    assert res.returncode == 2
    assert needle in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert "Traceback" not in res.stderr
    assert res.stdout == ""
    assert not out.exists()
