"""Hashes before parsing, types before use: a tampered bundle file, a manifest or streams
sidecar of the wrong types, each refused in one line (exit 2) before any work."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from aftc_jsb.cli import main
from aftc_jsb.learning.manifest import write_manifest
from aftc_jsb.resources import bundle_dir


@pytest.fixture
def bundle(tmp_path: Path) -> Path:
    """A copy of the shipped bundle ``data/cvf``, to tamper with."""
    copy = tmp_path / "bundle"
    shutil.copytree(bundle_dir(), copy)
    return copy


def _edit_json(path: Path, change: Callable[[dict[str, Any]], None]) -> None:
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))


def _refused(capsys: pytest.CaptureFixture[str], args: list[str]) -> str:
    """The one stderr line of ``aftc-jsb ARGS``, which must exit 2 without a traceback."""
    assert main(args) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def _run(bundle: Path, out: Path) -> list[str]:
    return ["run", "nominal", "--plant", "linear", "--models", str(bundle), "--out", str(out)]


def _no_files(folder: Path) -> bool:
    return not folder.exists() or not [p for p in folder.rglob("*") if p.is_file()]


def test_a_gain_that_cannot_be_parsed_is_reported_as_a_changed_file(
    bundle: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    gain = bundle / "gains" / "K_t_Q10_R1.json"
    _edit_json(gain, lambda d: d.update(K="abc"))
    line = _refused(capsys, _run(bundle, tmp_path / "out"))
    assert f"{gain} is corrupt or was changed" in line
    assert _no_files(tmp_path / "out")


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        (
            lambda m: m["files"]["trim_point.json"].update(sha256=12345),
            "(trim_point.json): sha256 must be 64 hex digits (a string), got 12345",
        ),
        (
            lambda m: m["files"]["trim_point.json"].update(size="4242"),
            "(trim_point.json): size must be a whole number of bytes >= 0, got '4242'",
        ),
        (
            lambda m: m.update(files=list(m["files"])),
            "'files' must be an object of file -> record, got list",
        ),
        (
            lambda m: m["files"]["linear_model.json"].update(derived_from=["a"]),
            "(linear_model.json): derived_from must be an object of file -> SHA-256",
        ),
        (lambda m: m.update(streams_sha256=7), "streams_sha256 must be a SHA-256"),
        (lambda m: m["files"].update({"trim_point.json": "x"}), "malformed file record 'x'"),
    ],
    ids=["sha256-number", "size-string", "files-list", "derived-list", "streams-sha", "record"],
)
def test_a_manifest_field_of_the_wrong_type_is_one_line(
    bundle: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    change: Callable[[dict[str, Any]], None],
    needle: str,
) -> None:
    _edit_json(bundle / "manifest.json", change)
    line = _refused(capsys, _run(bundle, tmp_path / "out"))
    assert needle in line and str(bundle / "manifest.json") in line
    assert _no_files(tmp_path / "out")


@pytest.mark.parametrize(
    ("dt", "needle"),
    [
        (0.0, "dt must be > 0, got 0.0"),
        (-0.01, "dt must be > 0, got -0.01"),
        ("0.01", "dt must be a real number, got '0.01'"),
        (float("nan"), "dt must be finite, got nan"),
    ],
    ids=["zero", "negative", "string", "nan"],
)
def test_a_streams_sidecar_with_a_meaningless_dt_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], dt: object, needle: str
) -> None:
    streams = tmp_path / "streams"
    shutil.copytree(bundle_dir() / "streams", streams)
    _edit_json(streams / "streams.json", lambda d: d.update(dt=dt))
    out = tmp_path / "K.json"
    line = _refused(capsys, ["learn", "--streams", str(streams), "--out", str(out)])
    assert f"{streams / 'streams.json'}: {needle}" in line
    assert not out.exists()


def test_a_bundle_whose_streams_name_another_aircraft_is_refused_on_opening(
    bundle: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    def other_aircraft(d: dict[str, Any]) -> None:
        d["aircraft"] = d["trim_point"]["aircraft"] = "F4N"

    _edit_json(bundle / "streams" / "streams.json", other_aircraft)
    write_manifest(bundle)  # trusted as it is: the check is on what it holds
    line = _refused(capsys, _run(bundle, tmp_path / "out"))
    assert f"{bundle / 'streams' / 'streams.json'} was made for aircraft F4N" in line
    assert "the bundle is for cvf" in line
    assert _no_files(tmp_path / "out")
