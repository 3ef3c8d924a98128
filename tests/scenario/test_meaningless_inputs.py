"""Inputs that cannot mean anything are refused naming the key: one stderr line, exit 2,
before any flight (the run's output folder is never made)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from aftc_jsb.cli import main
from aftc_jsb.scenario.parse import scenarios_dir, shipped_scenarios
from aftc_jsb.validate import read_toml


def _refused(capsys: pytest.CaptureFixture[str], tmp_path: Path, toml: str) -> str:
    """The one stderr line of ``aftc-jsb run`` on the scenario ``toml``: exit 2, no traceback,
    no output folder."""
    path = tmp_path / "scenario.toml"
    path.write_text(toml)
    out = tmp_path / "out"
    assert main(["run", str(path), "--plant", "linear", "--out", str(out)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err and captured.out == ""
    assert not out.exists()
    return lines[0]


def test_a_gust_without_a_direction_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    toml = "[disturbances.wind]\ngust_kt = 5.0\ngust_direction = [0.0, 0.0, 0.0]\n"
    line = _refused(capsys, tmp_path, toml)
    assert "disturbances.wind.gust_direction: [0.0, 0.0, 0.0] has no direction" in line


def test_a_deck_heave_beyond_the_deck_height_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    base = (scenarios_dir() / "carrier-nominal.toml").read_text()
    motion = "\n[ship.motion]\nheave_amplitude_ft = [1e6]\nheave_period_s = [10.0]\n"
    line = _refused(capsys, tmp_path, base + motion)
    assert (
        "ship.motion.heave_amplitude_ft: the deck motion moves the ramp by up to 1e+06 ft" in line
    )
    assert "deck_height_ft = 60 ft): the deck would go under the sea" in line


def test_a_steady_wind_at_the_approach_airspeed_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    line = _refused(capsys, tmp_path, "[disturbances.wind]\nsteady_kt = 200.0\n")
    assert (
        "scenario.disturbances.wind.steady_kt: 200 kt must be below the approach airspeed" in line
    )


@pytest.mark.parametrize(
    ("altitude", "x0", "needle"),
    [
        (2500.0, "[0.0, 80.0, 0.0, 0.0, 0.0]", "x0[1] (dalpha) = 80 deg is outside the envelope"),
        (2500.0, "[0.0, 0.0, 0.0, 0.0, -1000.0]", "x0[4] (dh) = -1000 m is outside the envelope"),
        (100.0, "[0.0, 0.0, 0.0, 0.0, -20.0]", "x0[4] (dh) = -20 m puts the aircraft 34 ft"),
    ],
    ids=["alpha-80-deg", "dh-minus-1000-m", "below-min-agl"],
)
def test_an_initial_state_outside_the_envelope_is_refused(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    altitude: float,
    x0: str,
    needle: str,
) -> None:
    toml = f"duration_s = 5.0\n[aircraft]\naltitude_ft = {altitude}\n[initial]\nx0 = {x0}\n"
    line = _refused(capsys, tmp_path, toml)
    assert f"scenario.initial.{needle}" in line and "at t = 0" in line


def _allowed(line: str) -> set[str]:
    match = re.search(r"\(allowed: ([^)]*)\)", line)
    assert match, line
    return set(match.group(1).split(", "))


def test_the_unknown_key_error_lists_every_valid_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    allowed = _allowed(_refused(capsys, tmp_path, "bogus = 1\n"))
    assert {"ship", "rate_hz"} <= allowed
    used = {
        key for name in shipped_scenarios() for key in read_toml(scenarios_dir() / f"{name}.toml")
    }
    assert used <= allowed  # every key a shipped scenario uses is listed
    fault = '[[faults]]\nactuator = "de"\nkind = "loss"\nonset_s = 1.0\nrho = 0.5\nbogus = 1\n'
    listed = _allowed(_refused(capsys, tmp_path, fault))
    assert {"end_s", "rho", "sigma", "stuck", "rate_limit", "position_limits"} <= listed
