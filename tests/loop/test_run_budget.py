"""A run's size is decided before the work: the memory estimate from duration x rate x columns
(exact for the log's arrays and DataFrame), refused past the limit in well under a second,
before any trim or JSBSim step; scenario files past the TOML limits, refused likewise."""

from __future__ import annotations

import json
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from timed_cli import assert_one_line_refusal, timed_cli

from aftc_jsb.carrier.ship import CS_SIZE
from aftc_jsb.errors import AftcError
from aftc_jsb.loop import budget
from aftc_jsb.loop.outputs import RunLog
from aftc_jsb.loop.ship import TRAJECTORY_PROPERTIES
from aftc_jsb.scenario.parse import parse_scenario, scenarios_dir

ENV = budget.MEMORY_ENV


def _scenario_file(path: Path, **top: Any) -> Path:
    """paper-fig-slow (60 s, the shipped bundle's 120 Hz) with top-level keys replaced."""
    lines = (scenarios_dir() / "paper-fig-slow.toml").read_text().splitlines()
    first_table = next(i for i, line in enumerate(lines) if line.startswith("["))
    head = [ln for ln in lines[:first_table] if ln.split("=")[0].strip() not in top]
    new = [f"{k} = {json.dumps(v)}" for k, v in top.items()]
    path.write_text("\n".join(new + head + lines[first_table:]) + "\n", encoding="utf-8")
    return path


@pytest.fixture
def hour_file(tmp_path: Path) -> Path:
    return _scenario_file(tmp_path / "hour.toml", name="hour", duration_s=3600.0)


# --- the estimate ------------------------------------------------------------------------------


def test_the_estimate_is_the_log_layout_exactly() -> None:
    """run_size's DataFrame bytes are those of RunLog.frame; its loop bytes cover the log."""
    frames, m = 1000, 3
    log = RunLog(frames, m, ("de", "dc", "dp"), 0.01, integral=("dh",))
    log.carrier = np.zeros((frames, CS_SIZE))
    log.trajectory = np.zeros((frames, len(TRAJECTORY_PROPERTIES)))
    size = budget.run_size(frames, m, q=1, ship=True, track=True)
    df = log.frame(frames)
    assert size.frame_bytes == int(df.memory_usage(index=False).sum())
    logged = log.LL.nbytes + log.fault_table.nbytes + log.t.nbytes
    assert size.loop_bytes > logged + log.carrier.nbytes + log.trajectory.nbytes
    assert size.peak_bytes == size.loop_bytes + 2 * size.frame_bytes


def test_the_default_limit_is_half_the_memory_capped(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(ENV, raising=False)
    monkeypatch.setattr(budget, "physical_memory_bytes", lambda: 16 * budget.GIB)
    assert budget.memory_limit_bytes()[0] == 8 * budget.GIB
    monkeypatch.setattr(budget, "physical_memory_bytes", lambda: 1024 * budget.GIB)
    assert budget.memory_limit_bytes()[0] == int(budget.DEFAULT_CAP_GIB * budget.GIB)
    monkeypatch.setenv(ENV, "2.5")
    assert budget.memory_limit_bytes() == (int(2.5 * budget.GIB), f"{ENV} = 2.5")


# --- the CLI: refused before any work ----------------------------------------------------------


@pytest.mark.slow
def test_an_hour_at_10_khz_is_refused_before_any_work(tmp_path: Path, hour_file: Path) -> None:
    out = tmp_path / "out"
    res = timed_cli(tmp_path, "run", str(hour_file), "--rate-hz", "10000", "--out", str(out))
    assert_one_line_refusal(res, "scenario hour: 3600 s at 10000 Hz is 36,000,000 frames")
    assert "GiB of memory" in res.lines[0] and "more than the limit of" in res.lines[0]
    assert ENV in res.lines[0]
    assert not out.exists()


@pytest.mark.slow
def test_the_limit_is_set_by_the_environment(tmp_path: Path, hour_file: Path) -> None:
    out = tmp_path / "out"
    res = timed_cli(
        tmp_path, "run", str(hour_file), "--rate-hz", "120", "--out", str(out), env={ENV: "0.3"}
    )
    assert_one_line_refusal(res, "is 432,000 frames")
    assert f"more than the limit of 0.3 GiB ({ENV} = 0.3)" in res.lines[0]
    assert not out.exists()


@pytest.mark.slow
def test_a_malformed_limit_is_one_line(tmp_path: Path, hour_file: Path) -> None:
    out = tmp_path / "out"
    res = timed_cli(
        tmp_path, "run", str(hour_file), "--rate-hz", "120", "--out", str(out), env={ENV: "lots"}
    )
    assert_one_line_refusal(res, f"{ENV} must be a number of GiB > 0, got 'lots'")
    assert not out.exists()


# --- the library: the runner refuses before the trim and JSBSim --------------------------------


def _no_jsbsim(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make any trim, restore or closed-loop set-up fail the test."""
    from aftc_jsb.loop import assemble, runner

    def forbidden(*_: Any, **__: Any) -> None:
        raise AssertionError("work started before the size was checked")

    monkeypatch.setattr(runner, "build_loop", forbidden)
    monkeypatch.setattr(runner, "restore", forbidden)
    monkeypatch.setattr(runner, "guard_bounds", forbidden)
    monkeypatch.setattr(assemble, "trim_at_rate", forbidden)


@pytest.mark.parametrize("plant", ["both", "continuous"])
def test_the_runner_refuses_at_the_bundles_rate_before_the_trim(
    monkeypatch: pytest.MonkeyPatch, hour_file: Path, plant: str
) -> None:
    from aftc_jsb.loop.runner import run

    raw = tomllib.loads(hour_file.read_text())
    scenario = parse_scenario(raw, default_name="hour")
    _no_jsbsim(monkeypatch)
    monkeypatch.setenv(ENV, "0.25")
    t0 = time.perf_counter()
    with pytest.raises(AftcError, match=r"scenario hour: 3600 s at 120 Hz is 432,000 frames"):
        run(scenario, plant=plant)
    assert time.perf_counter() - t0 < 1.0


# --- scenario files past the TOML limits -------------------------------------------------------


def _raw_file(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.slow
def test_a_scenario_nested_thousands_deep_is_one_line(tmp_path: Path) -> None:
    f = _raw_file(tmp_path / "deep.toml", "name = 'deep'\nx = " + "[" * 5000 + "]" * 5000 + "\n")
    res = timed_cli(tmp_path, "run", str(f), "--out", str(tmp_path / "out"))
    assert_one_line_refusal(res, "deep.toml: line 2 (key x): tables and arrays nested more than")
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_a_scenario_key_of_thousands_of_parts_is_one_line(tmp_path: Path) -> None:
    f = _raw_file(tmp_path / "dotted.toml", "a" + ".a" * 200_000 + " = 1\n")
    res = timed_cli(tmp_path, "check", str(f))
    assert_one_line_refusal(res, "dotted.toml: line 1: a dotted key of more than 32 parts")


@pytest.mark.slow
def test_a_scenario_integer_of_hundreds_of_digits_is_one_line(tmp_path: Path) -> None:
    f = _scenario_file(tmp_path / "big.toml", seed=10**300)
    res = timed_cli(tmp_path, "run", str(f), "--out", str(tmp_path / "out"))
    assert_one_line_refusal(res, "big.toml: seed: an integer of 301 digits, outside the 64-bit")
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_a_scenario_integer_of_thousands_of_digits_is_one_line(tmp_path: Path) -> None:
    f = _raw_file(tmp_path / "huge.toml", "seed = " + "9" * 5000 + "\n")
    res = timed_cli(tmp_path, "check", str(f))
    assert_one_line_refusal(res, "huge.toml: line 1 (key seed): an integer of thousands of digits")


@pytest.mark.slow
def test_a_scenario_name_of_200000_characters_is_one_line(tmp_path: Path) -> None:
    f = _scenario_file(tmp_path / "long.toml", name="n" * 200_000)
    res = timed_cli(tmp_path, "run", str(f), "--out", str(tmp_path / "out"))
    assert_one_line_refusal(res, "long.toml: name: 200,000 characters, more than the 200")
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_a_scenario_file_past_a_mebibyte_is_refused_unread(tmp_path: Path) -> None:
    f = _raw_file(tmp_path / "big.toml", "# padding\n" * 120_000)
    res = timed_cli(tmp_path, "check", str(f))
    assert_one_line_refusal(res, "big.toml: 1,200,000 bytes, more than a scenario file may have")
