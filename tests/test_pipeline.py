"""Trim -> identify -> learn on the real 6-DOF, and the commands around them."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np
import pytest

from aftc_jsb.errors import AftcError
from aftc_jsb.learning import relative_gain_error
from aftc_jsb.pipeline import learn_gain, model_gain_for, trim_and_identify
from aftc_jsb.sysid.identify import classify_longitudinal_modes, identify


@pytest.fixture(scope="module")
def identified(tmp_path_factory):  # noqa: ANN201
    return trim_and_identify("cvf", duration_s=120.0, out=tmp_path_factory.mktemp("bundle"))


def _mode(A: np.ndarray, name: str) -> complex:
    mode = classify_longitudinal_modes(A)[name]
    ev = mode["eigenvalues"] if isinstance(mode, dict) else mode[0]["eigenvalues"]
    return complex(np.atleast_1d(ev)[0])


def test_identified_short_period_and_phugoid_within_10_percent(identified) -> None:  # noqa: ANN001
    for name in ("short_period", "phugoid"):
        ref = _mode(identified.jacobian.a, name)
        got = _mode(identified.identified.a, name)
        assert abs(got - ref) / abs(ref) < 0.10, name


def test_identification_writes_the_bundle_and_a_figure(identified) -> None:  # noqa: ANN001
    d = identified.directory
    for name in (
        "trim_point.json",
        "linear_model_jacobian.json",
        "linear_model_identified.json",
        "streams/streams.parquet",
        "streams/streams.json",
        "identification.png",
    ):
        assert (d / name).stat().st_size > 0, name
    model = json.loads((d / "linear_model_identified.json").read_text())
    assert model["units"] == {"dv": "m/s", "dalpha": "deg", "dq": "deg/s", "dtheta": "deg",
                              "dh": "m", "de": "deg", "dc": "deg", "dp": "%"}  # fmt: skip
    assert model["trim_point"]["aircraft"] == "cvf"


def test_learning_from_6dof_streams_gives_a_stabilising_gain(identified) -> None:  # noqa: ANN001
    streams = identified.directory / "streams"
    Q, R = 10 * np.eye(5), np.eye(3)
    result = learn_gain(streams, Q, R)
    K_model = model_gain_for(streams, Q, R)
    assert relative_gain_error(result.K, K_model) < 0.10
    A, B = identified.jacobian.a, identified.jacobian.b
    assert np.linalg.eigvals(A - B @ result.K).real.max() < 0


def test_too_little_excitation_is_refused_naming_the_input() -> None:
    rng = np.random.default_rng(0)
    X = rng.standard_normal((2000, 5)).cumsum(axis=0) * 1e-3
    U = np.zeros((2000, 3))
    U[:, 0] = np.sin(np.arange(2000) / 50)
    U[:, 2] = np.cos(np.arange(2000) / 70)
    with pytest.raises(AftcError, match=r"dc"):
        identify(X, U, 1 / 120)


def test_identify_cli_finishes_within_a_minute(tmp_path) -> None:
    start = time.perf_counter()
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "aftc_jsb.cli",
            "identify",
            "--duration",
            "60",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    elapsed = time.perf_counter() - start
    assert res.returncode == 0, res.stderr
    assert "eigenvalues" in res.stdout and elapsed < 60.0


def test_learn_cli_prints_learned_and_model_based_gains(tmp_path, shipped_bundle) -> None:
    out = tmp_path / "K.json"
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "aftc_jsb.cli",
            "learn",
            "--streams",
            str(shipped_bundle / "streams"),
            "--r",
            "0.01",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    assert "model-based K" in res.stdout and "relative difference" in res.stdout
    saved = json.loads(out.read_text())
    assert np.allclose(saved["R"], 0.01 * np.eye(3))


def test_learn_cli_bad_weights_exit_2(shipped_bundle) -> None:
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "aftc_jsb.cli",
            "learn",
            "--streams",
            str(shipped_bundle / "streams"),
            "--r",
            "-1",
        ],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 2 and "R" in res.stderr and "Traceback" not in res.stderr
