"""``learn`` and ``identify`` from the command line: bad data refused in one line (exit 2),
partial streams only on request, PI usable, ``--dt`` honoured end to end."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from aftc_jsb.resources import bundle_dir
from aftc_jsb.sysid.streams import Streams, load, save

SHIPPED = bundle_dir() / "streams"


def run_cli(*args: str) -> tuple[subprocess.CompletedProcess[str], float]:
    t0 = time.perf_counter()
    res = subprocess.run(
        [sys.executable, "-m", "aftc_jsb.cli", *args], capture_output=True, text=True, timeout=300
    )
    return res, time.perf_counter() - t0


def _partial(folder: Path) -> Path:
    streams = load(SHIPPED)
    meta = {**streams.metadata, "n_frames": 7800, "termination": "ground at t = 65.000 s"}
    return save(Streams(streams.frame.iloc[:7800], meta), folder)


def _case(name: str, tmp: Path) -> tuple[list[str], str]:
    """(arguments, expected message) of one bad input, its files made in ``tmp``."""
    out = str(tmp / "K.json")
    learn = ["learn", "--out", out, "--streams"]
    if name == "missing folder":
        return [*learn, str(tmp / "nope")], f"streams folder {tmp / 'nope'} not found"
    if name == "partial":
        return [*learn, str(_partial(tmp / "s"))], "stopped early: ground at t = 65.000 s (7800 of"
    if name == "bad k0":
        (tmp / "k0.json").write_text(json.dumps({"K": np.ones((3, 4)).tolist()}))
        return [*learn, str(SHIPPED), "--method", "pi", "--k0", str(tmp / "k0.json")], "3x5"
    if name == "duration":
        return ["identify", "--duration", "1e6", "--out", str(tmp / "b")], "limit is 3600 s"
    if name == "dt":
        return ["identify", "--dt", "0", "--out", str(tmp / "b")], "dt must be > 0"
    s = tmp / "s"
    shutil.copytree(SHIPPED, s)
    if name == "empty sidecar":
        (s / "streams.json").write_text("{}")
        return [*learn, str(s)], "streams.json lacks key(s) aircraft"
    if name == "bit flip":
        data = bytearray((s / "streams.parquet").read_bytes())
        data[1000] ^= 0x10
        (s / "streams.parquet").write_bytes(bytes(data))
        return [*learn, str(s)], "streams.parquet is corrupt or was changed"
    streams = load(s)
    if name == "missing column":
        save(Streams(streams.frame.drop(columns=["x_dh"]), streams.metadata), s)
        return [*learn, str(s)], "lack column(s) x_dh"
    save(Streams(streams.frame.iloc[:0], {**streams.metadata, "n_frames": 0}), s)  # "empty"
    return [*learn, str(s)], "hold no frames"


CASES = [
    "missing folder",
    "empty sidecar",
    "missing column",
    "empty",
    "bit flip",
    "partial",
    "bad k0",
    "duration",
    "dt",
]


@pytest.mark.slow
@pytest.mark.parametrize("name", CASES)
def test_bad_data_is_one_line_exit_2_before_any_work(name: str, tmp_path: Path) -> None:
    args, needle = _case(name, tmp_path)
    res, elapsed = run_cli(*args)
    assert res.returncode == 2, (name, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], (name, res.stderr)
    assert "Traceback" not in res.stderr
    assert elapsed < 20.0, f"{name}: refused only after {elapsed:.1f} s"  # a loaded machine
    assert not (tmp_path / "K.json").exists()
    assert not [p for p in (tmp_path / "b").rglob("*") if p.is_file()]


@pytest.mark.parametrize("name", CASES)
def test_bad_data_is_refused_within_a_second(name: str, tmp_path: Path, capsys) -> None:
    """In process (imports done): the refusal comes before any work."""
    import aftc_jsb.pipeline  # noqa: F401  (imports are not the refusal's time)
    from aftc_jsb.cli import main

    args, needle = _case(name, tmp_path)
    t0 = time.perf_counter()
    assert main(args) == 2
    assert time.perf_counter() - t0 < 1.0, name
    assert needle in capsys.readouterr().err


@pytest.mark.slow
def test_partial_streams_are_learned_only_on_request_and_recorded(tmp_path: Path) -> None:
    streams = _partial(tmp_path / "s")
    out = tmp_path / "K.json"
    res, _ = run_cli("learn", "--streams", str(streams), "--allow-partial", "--out", str(out))
    assert res.returncode == 0, res.stderr
    saved = json.loads(out.read_text())
    assert saved["provenance"]["partial_streams"]["frames"] == 7800
    assert saved["provenance"]["partial_streams"]["termination"] == "ground at t = 65.000 s"
    assert any("stopped early" in note for note in saved["notes"])


@pytest.mark.slow
def test_policy_iteration_runs_from_the_cli(tmp_path: Path) -> None:
    """Default K0: the behaviour-policy gain of the streams; or --k0 a learned VI gain."""
    vi = json.loads((bundle_dir() / "gains" / "K_t_Q10_R1.json").read_text())
    for extra in ([], ["--k0", str(bundle_dir() / "gains" / "K_t_Q10_R1.json")]):
        out = tmp_path / "K.json"
        res, _ = run_cli("learn", "--streams", str(SHIPPED), "--method", "pi", "--out", str(out),
                         *extra)  # fmt: skip
        assert res.returncode == 0, res.stderr
        saved = json.loads(out.read_text())
        assert saved["method"] == "pi"
        assert np.allclose(saved["K"], vi["K"], rtol=0, atol=0.05 * np.abs(vi["K"]).max())
        assert ("K0" in saved["provenance"]) == (not extra)


@pytest.mark.slow
def test_a_gain_learned_into_a_bundle_is_listed_in_its_manifest(tmp_path: Path) -> None:
    bundle = tmp_path / "bundle"
    shutil.copytree(bundle_dir(), bundle)
    out = bundle / "gains" / "K_t_Q10_R2.json"
    res, _ = run_cli("learn", "--streams", str(bundle / "streams"), "--r", "2", "--out", str(out))
    assert res.returncode == 0, res.stderr
    from aftc_jsb.learning.bundle import ModelBundle

    assert ModelBundle.open(bundle).gain(10 * np.eye(5), 2 * np.eye(3)).method == "vi"


@pytest.mark.slow
def test_identify_honours_dt_end_to_end(tmp_path: Path) -> None:
    out = tmp_path / "b"
    res, _ = run_cli("identify", "--dt", "0.02", "--duration", "60", "--out", str(out))
    assert res.returncode == 0, res.stderr
    assert json.loads((out / "trim_point.json").read_text())["dt"] == 0.02
    streams = load(out / "streams")
    assert streams.metadata["dt"] == 0.02 and len(streams.frame) == 3000
    t, episode = streams.frame["t"].to_numpy(), streams.episodes()
    assert episode.max() == 2 and np.allclose(np.diff(t)[np.diff(episode) == 0], 0.02)
    from aftc_jsb.learning.bundle import ModelBundle

    assert ModelBundle.open(out).linear_model("identified").trim_point["dt"] == 0.02
