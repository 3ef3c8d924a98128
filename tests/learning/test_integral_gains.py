"""The integral action's gains in a bundle: learned from the bundle's own streams, named by the
integrated states, listed in the manifest, learned by the pipeline and ``aftc-jsb learn``."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

from aftc_jsb.cli import main
from aftc_jsb.learning import manifest as mf
from aftc_jsb.learning.augmented import augmented_model, split_gain
from aftc_jsb.learning.bundle import ModelBundle, gain_filename
from aftc_jsb.pipeline import gain_requests, learn_bundle_gains
from aftc_jsb.resources import bundle_dir
from aftc_jsb.scenario.parse import load_scenario

Q_AUG = np.diag([10.0] * 5 + [1.0])


@pytest.mark.parametrize("r", [1.0, 0.01])
def test_the_shipped_integral_gain_is_within_1_percent_of_the_augmented_riccati_gain(
    r: float,
) -> None:
    """K_t of [x; z] learned from the shipped streams against scipy's CARE on the augmented
    identified model ([[A, 0], [C, 0]], [[B], [0]]): 0.23 % (R = I), 0.27 % (R = 0.01 I)."""
    bundle = ModelBundle.open(bundle_dir())
    R = r * np.eye(3)
    learned = bundle.gain(Q_AUG, R, ("dh",))
    assert learned.K.shape == (3, 6) and learned.state_names[-1] == "int_dh"
    model = bundle.linear_model("identified")
    A, B = augmented_model(model.a, model.b, ("dh",))
    P = sla.solve_continuous_are(A, B, Q_AUG, R)
    K = np.linalg.solve(R, B.T @ P)
    assert np.linalg.norm(learned.K - K) / np.linalg.norm(K) < 0.01
    assert np.linalg.eigvals(A - B @ learned.K).real.max() < 0.0
    K_x, K_z = split_gain(learned)
    assert K_x.shape == (3, 5) and K_z.shape == (3, 1)
    entry = bundle.manifest["files"][f"gains/{gain_filename(Q_AUG, R, ('dh',))}"]
    assert entry["derived_from"] == {mf.STREAMS: bundle.streams_sha256}
    assert learned.provenance["streams_sha256"] == bundle.streams_sha256


def test_gain_file_names_say_the_integrated_states_and_a_non_default_weight() -> None:
    R = np.eye(3)
    assert gain_filename(10 * np.eye(5), R) == "K_t_Q10_R1.json"
    assert gain_filename(Q_AUG, R, ("dh",)) == "K_t_Q10_R1_int_dh.json"
    assert gain_filename(np.diag([10.0] * 5 + [0.1]), R, ("dh",)) == "K_t_Q10_R1_int_dh_w0.1.json"
    Q2 = np.diag([10.0] * 5 + [1.0, 1.0])
    assert gain_filename(Q2, 0.01 * R, ("dv", "dh")) == "K_t_Q10_R0.01_int_dv_dh.json"


def test_gain_requests_cover_every_q_r_and_integral_the_scenarios_use() -> None:
    names = ("paper-fig", "paper-fig-guarded-integral", "lqr-integral", "fault-stuck-integral")
    requests = gain_requests([load_scenario(n) for n in names])
    assert len(requests) == 2
    (Q0, R0, i0), (Q1, R1, i1) = requests
    assert i0 == () and Q0.shape == (5, 5) and len(R0) == 2
    assert i1 == ("dh",) and np.array_equal(Q1, Q_AUG)
    assert [float(R[0, 0]) for R in R1] == [1.0, 0.01]


def test_learned_into_a_bundle_from_its_own_streams_and_listed(tmp_path: Path) -> None:
    copy = tmp_path / "bundle"
    shutil.copytree(bundle_dir(), copy)
    for f in (copy / "gains").glob("*_int_*.json"):
        f.unlink()
    mf.write_manifest(copy)
    (path,) = learn_bundle_gains(copy, Q_AUG, [np.eye(3)], integral=("dh",))
    assert path.name == "K_t_Q10_R1_int_dh.json"
    bundle = ModelBundle.open(copy)
    assert bundle.manifest["files"][f"gains/{path.name}"]["derived_from"] == {
        mf.STREAMS: bundle.streams_sha256
    }
    shipped = ModelBundle.open(bundle_dir()).gain(Q_AUG, np.eye(3), ("dh",))
    assert np.allclose(bundle.gain(Q_AUG, np.eye(3), ("dh",)).K, shipped.K, rtol=1e-9)
    assert mf.build_manifest(copy) == mf.read_manifest(copy)


def test_learn_cli_learns_the_augmented_gain(tmp_path: Path, capsys) -> None:
    out = tmp_path / "K.json"
    streams = str(bundle_dir() / "streams")
    assert main(["learn", "--streams", streams, "--integral", "dh", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert np.array(data["K"]).shape == (3, 6) and np.array(data["Q"])[5, 5] == 1.0
    assert data["provenance"]["integral_action"]["integrated"] == ["dh"]
    assert "relative difference" in capsys.readouterr().out  # vs the augmented Jacobian CARE


def test_learn_cli_integral_repeated_or_listed_is_the_same(tmp_path: Path) -> None:
    streams = str(bundle_dir() / "streams")
    outs = [tmp_path / "a.json", tmp_path / "b.json"]
    assert main(["learn", "--streams", streams, "--integral", "dv", "--integral", "dh",
                 "--out", str(outs[0])]) == 0  # fmt: skip
    assert main(["learn", "--streams", streams, "--integral", "dh,dv", "--out", str(outs[1])]) == 0
    a, b = (json.loads(p.read_text()) for p in outs)
    assert a["provenance"]["integral_action"]["integrated"] == ["dv", "dh"]
    assert a["K"] == b["K"] and np.array(a["K"]).shape == (3, 7)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--integral", "dx"], r"--integral: state 'dx' is not in the streams"),
        (["--integral-weight", "2"], r"--integral-weight applies only with --integral"),
        (["--integral", "dh", "--integral-weight", "0"], r"--integral-weight must be > 0"),
    ],
)
def test_learn_cli_refuses_bad_integral_arguments(args: list[str], needle: str, capsys) -> None:
    streams = str(bundle_dir() / "streams")
    assert main(["learn", "--streams", streams, *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and re.search(needle, err), err
