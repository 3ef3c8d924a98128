"""Command-line requests that cannot mean anything: one stderr line naming the cause, exit 2
before any work; an identification less stable than its Jacobian: exit 1, bundle written."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pandas as pd
import pytest
from test_cli import run_cli

import aftc_jsb.pipeline as pl
from aftc_jsb.cli import main
from aftc_jsb.learning.bundle import ModelBundle
from aftc_jsb.resources import bundle_dir
from aftc_jsb.sysid.modes import compare_eigenvalues
from aftc_jsb.sysid.streams import Streams


def _one_line(capsys: pytest.CaptureFixture[str], args: list[str], code: int = 2) -> str:
    """The one stderr line of ``aftc-jsb ARGS`` (in process), which exits ``code``."""
    assert main(args) == code
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.slow
def test_acmi_of_a_linear_run_is_refused_as_the_campaign_refuses_it(tmp_path: Path) -> None:
    out = tmp_path / "out"
    res = run_cli("run", "nominal", "--plant", "linear", "--acmi", "--out", str(out))
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        "aftc-jsb: error: --acmi: the run flies no 6-DOF (plant = linear)"
    ]
    assert not out.exists()


@pytest.mark.parametrize(
    ("option", "value", "shown"),
    [("--r", "1e-300", "1e-300"), ("--q", "1e300", "1e+300"), ("--r", "inf", "inf"),
     ("--r", "nan", "nan")],
    ids=["r-tiny", "q-huge", "r-inf", "r-nan"],
)  # fmt: skip
def test_learn_refuses_weights_outside_the_bounds(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], option: str, value: str, shown: str
) -> None:
    out = tmp_path / "sub" / "K.json"
    streams = str(bundle_dir() / "streams")
    line = _one_line(capsys, ["learn", "--streams", streams, option, value, "--out", str(out)])
    name = f"{option} ({option[2:].upper()})"
    assert f"{name} = {shown} must be finite and in [1e-08, 1e+08]" in line
    assert not out.parent.exists()  # refused before the output folder is made


def test_learn_refuses_streams_whose_sidecar_and_trim_name_other_aircraft(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    streams = tmp_path / "streams"
    shutil.copytree(bundle_dir() / "streams", streams)
    sidecar = streams / "streams.json"
    meta = json.loads(sidecar.read_text())
    sidecar.write_text(json.dumps({**meta, "aircraft": "F4N"}))
    out = tmp_path / "K.json"
    line = _one_line(capsys, ["learn", "--streams", str(streams), "--out", str(out)])
    assert f"{sidecar}: the streams name aircraft 'F4N' but their trim point names 'cvf'" in line
    assert not out.exists()


@pytest.fixture
def bundle(tmp_path: Path) -> Path:
    """A copy of the shipped bundle (it holds four learned gains)."""
    copy = tmp_path / "bundle"
    shutil.copytree(bundle_dir(), copy)
    return copy


def test_identify_onto_a_bundle_with_gains_needs_replace(
    bundle: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = sorted(p.name for p in (bundle / "gains").iterdir())
    line = _one_line(capsys, ["identify", "--out", str(bundle)])
    assert f"{bundle} holds 4 learned gain(s) (K_t_Q10_R0.01.json" in line
    assert "pass --replace to replace it" in line
    assert sorted(p.name for p in (bundle / "gains").iterdir()) == before


def _unstable_identification(out: Path) -> pl.IdentifyResult:
    """What trim_and_identify returns for a bundle (written at ``out``, no gains) whose
    identified height mode is unstable (A + 0.01 I) where the Jacobian's is not."""
    shutil.rmtree(out)
    shutil.copytree(bundle_dir(), out, ignore=shutil.ignore_patterns("gains"))
    opened = ModelBundle.open(out)
    jac = opened.linear_model("jacobian")
    A = jac.a + 0.01 * np.eye(len(jac.a))
    streams = Streams(frame=pd.DataFrame({"t": [0.0]}), metadata={})
    return pl.IdentifyResult(
        out, opened.trim_point, jac, jac, SimpleNamespace(method="least squares"),  # type: ignore[arg-type]
        compare_eigenvalues(jac.a, A), streams,
    )  # fmt: skip


def test_an_identification_unstable_where_the_jacobian_is_not_exits_1(
    bundle: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def identify(*args: Any, out: str, **kwargs: Any) -> pl.IdentifyResult:
        return _unstable_identification(Path(out))

    monkeypatch.setattr(pl, "trim_and_identify", identify)
    line = _one_line(capsys, ["identify", "--out", str(bundle), "--replace"], code=1)
    assert line.startswith("aftc-jsb: error: the identified model is unstable where the Jacobian")
    assert "(eigenvalues, Jacobian -> identified: " in line and line.count(" -> ") == 6
    assert "(unstable)" in line and f"{bundle} is written" in line
    assert (bundle / "linear_model_identified.json").is_file()  # the work is kept
    assert not (bundle / "gains").exists()
