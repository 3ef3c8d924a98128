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


def test_run_with_a_law_from_a_file(tmp_path, shipped_bundle) -> None:
    from aftc_jsb.scenario.parse import scenarios_dir

    law_file = tmp_path / "mylaw.py"
    law_file.write_text(
        "from aftc_jsb.loop.law import LqrLaw\n\n"
        "def half(scenario, gains, m):\n"
        "    return LqrLaw(0.5 * gains.K_t)\n"
    )
    text = (scenarios_dir() / "fault-loss.toml").read_text()
    text = text.replace("duration_s = 60.0", "duration_s = 2.0").replace(
        "onset_s = 15.0", "onset_s = 1.0"
    )
    text = text.replace('models = "data/cvf"', f'models = "{shipped_bundle}"')
    patched = tmp_path / "short.toml"
    patched.write_text(text)
    ok = run_cli("run", str(patched), "--law", f"{law_file}:half", "--out", str(tmp_path / "o"))
    assert ok.returncode == 0, ok.stderr
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["info"]["law"] == "external (Python)"
    bad = run_cli("run", str(patched), "--law", f"{law_file}:missing", "--out", str(tmp_path))
    assert bad.returncode == 2 and "no callable 'missing'" in bad.stderr
