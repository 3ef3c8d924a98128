"""A flown run is never thrown away: the log and the summary are written first, every later
product (figures, the ACMI recording) is optional and its failure is recorded, a full disk
keeps the previous set, an interrupt while writing keeps a complete set."""

from __future__ import annotations

import errno
import hashlib
import json
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
from patched_scenarios import patched_scenario

from aftc_jsb import cli
from aftc_jsb.analysis import run_files
from aftc_jsb.analysis.run_files import FLOWN_FILES, save_run
from aftc_jsb.errors import OutputError
from aftc_jsb.experiments.campaign import backends
from aftc_jsb.loop.runner import run
from aftc_jsb.scenario.parse import scenarios_dir

# a 6-DOF with no law, pitched up hard: it leaves the envelope on |dalpha| at t = 0.26 s
DIVERGING = {
    "duration_s": 3.0,
    "initial": {"x0": [0.0, 5.0, 8.0, 0.0, 0.0]},
    "law": {"kind": "none"},
}
ENVELOPE_STOP = "envelope: |dalpha|"


def _diverging_toml(tmp_path: Path, bundle: Path) -> Path:
    """nominal.toml turned into DIVERGING, as a file for the command line."""
    text = (scenarios_dir() / "nominal.toml").read_text()
    text = text.replace("duration_s = 60.0", "duration_s = 3.0")
    text = text.replace('models = "data/cvf"', f'models = "{bundle}"')
    text = text.replace("x0 = [0.7, -1.0, 0.8, 1.2, 1.3]", "x0 = [0.0, 5.0, 8.0, 0.0, 0.0]")
    text = text.replace('kind = "adaptive"', 'kind = "none"')
    path = tmp_path / "diverging.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def stopped_run() -> Any:
    """A flown 6-DOF run that stopped on the envelope, with its trajectory (for ACMI)."""
    result = run(patched_scenario("nominal", **DIVERGING), plant="6dof", track=True)
    assert result.terminations["6dof"].startswith(ENVELOPE_STOP)
    return result


def _digest(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


def _no_temporaries(folder: Path) -> bool:
    return not any(".aftc-tmp-" in p.name for p in folder.iterdir())


@pytest.mark.slow
def test_acmi_of_a_run_stopped_on_the_envelope_is_written(tmp_path, shipped_bundle) -> None:
    """The stop reason carries '|', the event separator: escaped, every file written."""
    out = tmp_path / "o"
    res = subprocess.run(
        [sys.executable, "-m", "aftc_jsb.cli", "run",
         str(_diverging_toml(tmp_path, shipped_bundle)), "--plant", "6dof", "--acmi",
         "--out", str(out)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert res.stderr == ""
    names = {p.name for p in out.iterdir()}
    assert {"log.parquet", "summary.json", "fig1_estimates.png", "flight.acmi"} <= names
    bookmark = [ln for ln in (out / "flight.acmi").read_text().splitlines() if "Bookmark" in ln]
    assert len(bookmark) == 1 and "\u2223dalpha\u2223 = 6.0" in bookmark[0]
    assert bookmark[0].count("|") == 2  # Event=Bookmark|<id>|<text>: the text has none
    summary = json.loads((out / "summary.json").read_text())
    assert "outputs" not in summary  # complete: nothing to report
    assert summary["plants"]["6dof"]["termination"].startswith(ENVELOPE_STOP)


@pytest.mark.parametrize(
    "failure",
    [RuntimeError("renderer broke"), OSError(errno.ENOSPC, "No space left on device")],
    ids=["error", "disk-full"],
)
def test_a_product_that_fails_is_recorded_and_the_rest_written(
    tmp_path, stopped_run, monkeypatch, failure
) -> None:
    def broken(*args: Any, **kwargs: Any) -> Path:
        raise failure

    monkeypatch.setattr(run_files, "figure_states", broken)
    saved = save_run(stopped_run, tmp_path)
    assert not saved.complete
    cause = saved.failures["fig2_states.png"]
    assert cause.startswith(type(failure).__name__) and str(failure.args[-1]) in cause
    names = {p.name for p in tmp_path.iterdir()}
    assert names == {"log.parquet", "summary.json", "fig1_estimates.png", "fig3_inputs.png",
                     "flight.acmi"}  # fmt: skip
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["outputs"]["complete"] is False
    assert summary["outputs"]["failed"] == {"fig2_states.png": cause}
    assert "fig2_states.png" not in summary["outputs"]["written"]
    assert len(pd.read_parquet(tmp_path / "log.parquet")) == stopped_run.log.shape[0]


@pytest.mark.slow
def test_the_command_line_reports_a_missing_product_and_exits_1(
    tmp_path, shipped_bundle, monkeypatch, capsys
) -> None:
    def broken(*args: Any, **kwargs: Any) -> Path:
        raise ValueError("text must not contain '|'")

    monkeypatch.setattr(run_files, "write_run_acmi", broken)
    out = tmp_path / "o"
    scenario = _diverging_toml(tmp_path, shipped_bundle)
    code = cli.main(["run", str(scenario), "--plant", "6dof", "--acmi", "-q", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1
    assert err == [f"aftc-jsb: error: {out}/flight.acmi not written: ValueError: text must not "
                   "contain '|'"]  # fmt: skip
    assert {"log.parquet", "summary.json"} <= {p.name for p in out.iterdir()}


@pytest.mark.slow
def test_a_full_disk_on_the_log_keeps_the_previous_set(tmp_path, stopped_run, monkeypatch) -> None:
    save_run(stopped_run, tmp_path)
    before = _digest(tmp_path)

    def full(self: pd.DataFrame, path: Any, **kwargs: Any) -> None:
        Path(path).write_bytes(b"PAR1 half")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(pd.DataFrame, "to_parquet", full)
    with pytest.raises(OutputError) as info:
        save_run(stopped_run, tmp_path)
    message = str(info.value)
    assert message == (f"cannot write {tmp_path}/log.parquet: No space left on device (the "
                       f"previous outputs in {tmp_path} are kept)")  # fmt: skip
    assert "\n" not in message
    assert _digest(tmp_path) == before and _no_temporaries(tmp_path)


def test_a_full_disk_at_the_command_line_is_one_line_exit_1(
    tmp_path, shipped_bundle, monkeypatch, capsys
) -> None:
    def full(self: pd.DataFrame, path: Any, **kwargs: Any) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(pd.DataFrame, "to_parquet", full)
    out = tmp_path / "o"
    scenario = _diverging_toml(tmp_path, shipped_bundle)
    code = cli.main(["run", str(scenario), "--plant", "6dof", "-q", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1
    assert len(err) == 1 and f"cannot write {out}/log.parquet: No space left" in err[0]
    assert list(out.iterdir()) == []


def test_an_interrupt_during_the_log_write_is_held_until_the_summary_is_written(
    tmp_path, stopped_run, monkeypatch
) -> None:
    """A real SIGINT while the log is written: held back; the log and the summary are written,
    the products are recorded as interrupted, the set committed, then the interrupt raised."""
    real = pd.DataFrame.to_parquet

    def interrupted(self: pd.DataFrame, path: Any, **kwargs: Any) -> None:
        signal.raise_signal(signal.SIGINT)
        real(self, path, **kwargs)

    monkeypatch.setattr(pd.DataFrame, "to_parquet", interrupted)
    (tmp_path / "fig1_estimates.png").write_bytes(b"a previous run's figure")
    with pytest.raises(KeyboardInterrupt):
        save_run(stopped_run, tmp_path)
    assert {p.name for p in tmp_path.iterdir()} == set(FLOWN_FILES)  # the old figure retired
    assert len(pd.read_parquet(tmp_path / "log.parquet")) == stopped_run.log.shape[0]
    failed = json.loads((tmp_path / "summary.json").read_text())["outputs"]["failed"]
    assert set(failed) == {"fig1_estimates.png", "fig2_states.png", "fig3_inputs.png",
                           "flight.acmi"}  # fmt: skip
    assert set(failed.values()) == {"interrupted before it was written"}


@pytest.mark.slow
def test_an_interrupt_between_products_keeps_those_written(
    tmp_path, stopped_run, monkeypatch
) -> None:
    def interrupt(*args: Any, **kwargs: Any) -> Path:
        raise KeyboardInterrupt

    monkeypatch.setattr(run_files, "figure_inputs", interrupt)
    with pytest.raises(KeyboardInterrupt):
        save_run(stopped_run, tmp_path)
    names = {p.name for p in tmp_path.iterdir()}
    assert names == {*FLOWN_FILES, "fig1_estimates.png", "fig2_states.png"}
    failed = json.loads((tmp_path / "summary.json").read_text())["outputs"]["failed"]
    assert set(failed) == {"fig3_inputs.png", "flight.acmi"}


@pytest.mark.slow
def test_a_campaign_row_whose_outputs_were_not_all_written_is_failed(tmp_path, monkeypatch) -> None:
    """The campaign worker (in-process here) flies, keeps the metrics, and fails the row."""
    import tomllib

    def broken(*args: Any, **kwargs: Any) -> Path:
        raise ValueError("renderer broke")

    monkeypatch.setattr(run_files, "write_run_acmi", broken)
    raw = tomllib.loads((scenarios_dir() / "nominal.toml").read_text())
    raw.update(DIVERGING)
    task = {"run_id": "r0000", "scenario": raw, "plant": "6dof", "source": "test",
            "log_dir": str(tmp_path / "r0000"), "acmi": True}  # fmt: skip
    row = backends.execute_run(task)
    assert row["status"] == "failed"
    assert row["error"] == ("outputs not all written: flight.acmi not written: ValueError: "
                            "renderer broke")  # fmt: skip
    assert row["summary"]["6dof"]["termination"].startswith(ENVELOPE_STOP)
    assert {"log.parquet", "summary.json"} <= {p.name for p in (tmp_path / "r0000").iterdir()}
