"""A campaign's size is decided from its spec before any value is generated; spec and base files
past the TOML limits, a campaign whose every run fails validation, and a scheduler address
where no Dask scheduler answers are refused with one line, fast; failed rows exit 1; a re-run
replaces the folder's campaign as one set."""

from __future__ import annotations

import hashlib
import http.server
import json
import socket
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
from campaign_specs import write_spec
from timed_cli import Timed, assert_one_line_refusal, timed_cli

from aftc_jsb.experiments.campaign import (
    CampaignSettings,
    backends,
    dask_backend,
    parse_spec,
    run_campaign,
)
from aftc_jsb.experiments.campaign import run as campaign_run
from aftc_jsb.experiments.campaign.run import CAMPAIGN_FILES

TWO: dict[str, Any] = {
    "name": "two",
    "base": "fault-loss",
    "plant": "linear",
    "duration_s": 2.0,
    "overrides": {"faults[0].onset_s": 1.0},
    "grid": {"faults[0].rho": [0.25, 0.5]},
}


def _campaign(tmp_path: Path, spec: Path, *extra: str) -> tuple[Timed, Path]:
    out = tmp_path / "out"
    return timed_cli(tmp_path, "campaign", str(spec), "--out", str(out), "-q", *extra), out


def _files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir()) if folder.exists() else []


# --- the size from the spec ------------------------------------------------------------------


@pytest.mark.slow
def test_a_billion_value_linspace_is_refused_from_its_count(tmp_path: Path) -> None:
    grid = {"faults[0].rho": {"linspace": [0, 1, 1_000_000_000]}}
    spec = write_spec(tmp_path / "big.toml", {**TWO, "grid": grid})
    res, out = _campaign(tmp_path, spec)
    assert_one_line_refusal(
        res,
        'big.toml: 1,000,000,000 runs is more than the limit of 100,000 (grid."faults[0].rho": '
        "1,000,000,000)",
    )
    assert _files(out) == []


@pytest.mark.slow
def test_a_grid_times_random_samples_past_the_limit_is_refused(tmp_path: Path) -> None:
    spec = {
        **TWO,
        "grid": {"faults[0].rho": [0.1, 0.2, 0.3], "faults[0].onset_s": {"logspace": [0.1, 1, 7]}},
        "random": {"n": 5000, "initial.x0[1]": {"uniform": [-1.0, 1.0]}},
    }
    res, out = _campaign(tmp_path, write_spec(tmp_path / "mix.toml", spec))
    assert_one_line_refusal(
        res,
        'mix.toml: 105,000 runs is more than the limit of 100,000 (grid."faults[0].rho": 3 x '
        'grid."faults[0].onset_s": 7 x random.n: 5,000)',
    )
    assert _files(out) == []


# --- spec and base files past the TOML limits --------------------------------------------------


@pytest.mark.slow
def test_a_spec_nested_thousands_deep_is_one_line(tmp_path: Path) -> None:
    spec = tmp_path / "deep.toml"
    spec.write_text('base = "fault-loss"\n[grid]\nx = ' + "[" * 5000 + "]" * 5000 + "\n")
    res, out = _campaign(tmp_path, spec)
    assert_one_line_refusal(res, "deep.toml: line 3 (key x): tables and arrays nested more than 32")
    assert _files(out) == []


@pytest.mark.slow
def test_a_spec_integer_of_hundreds_of_digits_is_one_line(tmp_path: Path) -> None:
    res, out = _campaign(tmp_path, write_spec(tmp_path / "seed.toml", {**TWO, "seed": 10**300}))
    assert_one_line_refusal(res, "seed.toml: seed: an integer of 301 digits, outside the 64-bit")
    assert _files(out) == []


@pytest.mark.slow
def test_a_spec_name_of_200000_characters_is_one_line(tmp_path: Path) -> None:
    spec = write_spec(tmp_path / "name.toml", {**TWO, "name": "n" * 200_000})
    res, out = _campaign(tmp_path, spec)
    assert_one_line_refusal(res, "name.toml: name: 200,000 characters, more than the 200 it may")
    assert _files(out) == []


@pytest.mark.slow
def test_a_base_scenario_nested_thousands_deep_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "base.toml").write_text("x = " + "{a = " * 3000 + "1" + "}" * 3000 + "\n")
    spec = write_spec(tmp_path / "s.toml", {**TWO, "base": "base.toml"})
    res, out = _campaign(tmp_path, spec)
    assert_one_line_refusal(res, "s.toml: base: ")
    assert "base.toml: line 1 (key x): tables and arrays nested more than 32" in res.lines[0]
    assert _files(out) == []


# --- what would fail every row is refused; failed rows exit 1 ---------------------------------


@pytest.mark.slow
def test_a_base_that_fails_every_run_is_refused_before_any_worker(tmp_path: Path) -> None:
    spec = write_spec(tmp_path / "r4.toml", {**TWO, "overrides": {"law.r4": -1.0}})
    res, out = _campaign(tmp_path, spec)
    assert_one_line_refusal(
        res,
        "r4.toml: all 2 runs fail the scenario validation, none was started (run r0000: "
        "scenario.law.r4: must be > 0, got -1)",
    )
    assert _files(out) == []


@pytest.mark.slow
def test_grid_values_that_all_fail_are_refused_before_any_worker(tmp_path: Path) -> None:
    spec = write_spec(tmp_path / "rho.toml", {**TWO, "grid": {"faults[0].rho": [1.5, 2.0]}})
    res, out = _campaign(tmp_path, spec)
    assert_one_line_refusal(res, "(run r0000: scenario.faults[0].rho: must be in [0, 1], got 1.5)")
    assert _files(out) == []


@pytest.mark.slow
def test_a_campaign_with_failed_rows_exits_1(tmp_path: Path) -> None:
    spec = write_spec(tmp_path / "some.toml", {**TWO, "grid": {"faults[0].rho": [0.5, 1.5]}})
    res, out = _campaign(tmp_path, spec, "--workers", "1")
    assert res.returncode == 1, res.stderr
    assert res.lines == [
        f"aftc-jsb: error: 1 of 2 runs failed (their reasons: the error column of "
        f"{out / 'summary.csv'})"
    ]
    assert "2 runs, 1 failed" in res.stdout
    assert _files(out) == ["campaign.json", "campaign.png", "summary.csv", "summary.parquet"]
    assert list(pd.read_parquet(out / "summary.parquet")["status"]) == ["ok", "failed"]


# --- a scheduler address where no Dask scheduler answers ---------------------------------------


@pytest.fixture
def listener() -> Iterator[Callable[[bytes | None], int]]:
    """A TCP listener on 127.0.0.1 that accepts and sends ``greeting`` (None: nothing)."""
    socks: list[socket.socket] = []

    def start(greeting: bytes | None) -> int:
        server = socket.create_server(("127.0.0.1", 0))
        socks.append(server)

        def serve() -> None:
            while True:
                try:
                    conn, _ = server.accept()
                except OSError:
                    return
                socks.append(conn)
                if greeting is not None:
                    conn.sendall(greeting)

        threading.Thread(target=serve, daemon=True).start()
        return server.getsockname()[1]

    yield start
    for s in socks:
        s.close()


@pytest.fixture
def http_port() -> Iterator[int]:
    """A real HTTP server on 127.0.0.1 (it answers requests; the probe sends none)."""
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield server.server_address[1]
    server.shutdown()
    server.server_close()


def _free_port() -> int:
    with socket.create_server(("127.0.0.1", 0)) as s:
        return s.getsockname()[1]


def _scheduler_refusal(tmp_path: Path, port: int, needle: str) -> None:
    spec = write_spec(tmp_path / "dask.toml", TWO)
    address = f"tcp://127.0.0.1:{port}"
    res, out = _campaign(tmp_path, spec, "--scheduler", address)
    assert_one_line_refusal(res, f"cannot connect to the Dask scheduler {address}: {needle}", 5.0)
    assert _files(out) == []


@pytest.mark.slow
def test_a_closed_port_as_scheduler_fails_at_once(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    _scheduler_refusal(tmp_path, _free_port(), "Connection refused")


@pytest.mark.slow
def test_a_silent_listener_as_scheduler_fails_within_5_s(tmp_path: Path, listener: Any) -> None:
    pytest.importorskip("distributed")
    _scheduler_refusal(
        tmp_path,
        listener(None),
        "the port accepts connections but sent no Dask handshake within 2 s",
    )


@pytest.mark.slow
def test_an_http_server_as_scheduler_fails_within_5_s(tmp_path: Path, http_port: int) -> None:
    pytest.importorskip("distributed")
    _scheduler_refusal(
        tmp_path, http_port, "the port accepts connections but sent no Dask handshake within 2 s"
    )


@pytest.mark.slow
def test_a_listener_answering_http_as_scheduler_fails_at_once(
    tmp_path: Path, listener: Any
) -> None:
    pytest.importorskip("distributed")
    port = listener(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
    _scheduler_refusal(tmp_path, port, "the port answers, but not as a Dask scheduler")


def test_a_real_scheduler_passes_the_probe() -> None:
    pytest.importorskip("distributed")
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=0, processes=False, protocol="tcp://", host="127.0.0.1", dashboard_address=None
    ) as cluster:
        dask_backend.probe_scheduler(cluster.scheduler_address)
        client, own = dask_backend._dask_client(cluster.scheduler_address)
        assert own and client.scheduler.address == cluster.scheduler_address
        client.close()


# --- a re-run replaces the folder's campaign as one set ----------------------------------------


def _serial(stop_after: int | None = None) -> Callable:
    """run_pool's stand-in: the runs in this process; KeyboardInterrupt after ``stop_after``."""

    def run_pool(tasks: list, n: int, method: str, on_result: Callable, timing: dict) -> None:
        for i, task in enumerate(tasks):
            if stop_after is not None and i == stop_after:
                raise KeyboardInterrupt
            on_result(backends.execute_run(task))

    return run_pool


def _digests(folder: Path) -> dict[str, str]:
    return {
        name: hashlib.sha256((folder / name).read_bytes()).hexdigest()
        for name in CAMPAIGN_FILES
        if (folder / name).is_file()
    }


@pytest.fixture
def finished(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A folder holding a finished campaign (both runs ok, campaign.png drawn)."""
    monkeypatch.setattr(campaign_run, "run_pool", _serial())
    out = tmp_path / "camp"
    run_campaign(parse_spec(TWO), out, CampaignSettings(progress=False))
    assert _files(out) == ["campaign.json", "campaign.png", "summary.csv", "summary.parquet"]
    return out


def test_an_interrupted_rerun_retires_the_old_figure_with_its_set(
    finished: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(campaign_run, "run_pool", _serial(stop_after=1))
    rerun = {**TWO, "grid": {"faults[0].rho": [0.75, 0.8]}}
    with pytest.raises(KeyboardInterrupt):
        run_campaign(parse_spec(rerun), finished, CampaignSettings(progress=False))
    assert _files(finished) == ["campaign.json", "summary.csv", "summary.parquet"]
    df = pd.read_parquet(finished / "summary.parquet")
    assert list(df["faults[0].rho"]) == [0.75, 0.8]
    assert list(df["status"]) == ["ok", "cancelled"]
    info = json.loads((finished / "campaign.json").read_text())
    assert info["backend"].endswith("(interrupted)") and info["spec"]["grid"] == rerun["grid"]


def test_an_interrupt_while_writing_keeps_the_old_set_whole(
    finished: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    before = _digests(finished)

    def interrupted(*_: Any, **__: Any) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(campaign_run, "plot_campaign", interrupted)
    rerun = {**TWO, "grid": {"faults[0].rho": [0.75, 0.8]}}
    with pytest.raises(KeyboardInterrupt):
        run_campaign(parse_spec(rerun), finished, CampaignSettings(progress=False))
    assert _digests(finished) == before
    assert _files(finished) == ["campaign.json", "campaign.png", "summary.csv", "summary.parquet"]
