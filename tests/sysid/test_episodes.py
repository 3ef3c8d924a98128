"""Episodic streams: N short flights from one restored trim point, kept apart downstream."""

from __future__ import annotations

import time

import numpy as np
import pytest

from aftc_jsb.errors import AftcError
from aftc_jsb.learning import build_learning_data
from aftc_jsb.learning.settings import DataOptions
from aftc_jsb.learning.synthetic import approach_aircraft, multisine, zoh_simulate
from aftc_jsb.pipeline import (
    FlightCondition,
    IdentifySettings,
    collect_streams,
    trim_and_identify,
)
from aftc_jsb.plant.linearize import jacobian
from aftc_jsb.plant.trim import trim
from aftc_jsb.sysid.episodes import plan_episodes
from aftc_jsb.sysid.identify import identify
from aftc_jsb.sysid.integration import IntegratorScheme
from aftc_jsb.sysid.streams import Streams, load, save

DT = 1.0 / 120.0


@pytest.fixture(scope="module")
def episodic(cvf_trim):
    return collect_streams(cvf_trim, jacobian(cvf_trim), 30.0, 10.0, seed=3)


def test_episodes_restart_from_the_trim_point_with_their_own_seed(episodic) -> None:
    ep = episodic.episodes()
    assert sorted(set(ep.tolist())) == [0, 1, 2]
    meta = episodic.metadata["episodes"]
    assert meta["seeds"] == [3, 4, 5] and meta["count"] == 3
    starts = [np.flatnonzero(ep == i)[0] for i in range(3)]
    x0 = episodic.frame[[c for c in episodic.frame.columns if c.startswith("x_")]].to_numpy()
    for s in starts:
        assert np.allclose(x0[s], x0[0], atol=1e-12)
        assert episodic.frame["t"].iloc[s] == 0.0
    low, high = meta["altitude_band_ft"]
    assert low > -160.0 and high <= 1.0  # 10 s episodes stay within about 150 ft


def test_inputs_are_delayed_within_each_episode(episodic) -> None:
    _, _, U = episodic.arrays()
    ep = episodic.episodes()
    for i in range(3):
        assert np.all(U[np.flatnonzero(ep == i)[0]] == 0.0)


def test_episode_column_round_trips_and_old_streams_are_one_episode(
    episodic,
    tmp_path,
    shipped_bundle,
) -> None:
    back = load(save(episodic, tmp_path / "s"))
    assert np.array_equal(back.episodes(), episodic.episodes())
    shipped = load(shipped_bundle / "streams")
    keep = [c for c in shipped.frame.columns if c != "episode" and not c.startswith("uthr")]
    meta = {k: v for k, v in shipped.metadata.items() if k not in ("episodes", "integrators")}
    old = load(save(Streams(shipped.frame[keep], meta), tmp_path / "old"))
    assert not old.episodes().any() and not old.thrust_logged
    assert old.integrators() == IntegratorScheme()  # streams before the record: JSBSim's defaults
    _, _, U = old.arrays()
    assert np.allclose(U[1:, 2], (shipped.frame["u_dp"] - shipped.frame["uref_dp"])[:-1])


def test_plan_episodes_cuts_the_total() -> None:
    assert plan_episodes(120.0, 10.0, DT) == (12, 1200)
    assert plan_episodes(120.0, None, DT) == (1, 14400)
    assert plan_episodes(25.0, 10.0, DT) == (3, 1000)


def _episodes(n_ep: int, frames: int) -> tuple[np.ndarray, ...]:
    A, B = approach_aircraft()
    Xs, Us = [], []
    for i in range(n_ep):
        E = multisine(frames, B.shape[1], DT, seed=i, wmin=0.05, amp=0.5)
        x0 = np.random.default_rng(i).normal(size=A.shape[0])
        s = zoh_simulate(A, B, DT, E, x0=x0)
        Xs.append(s.X)
        Us.append(s.U)
    ep = np.repeat(np.arange(n_ep), frames)
    return A, B, np.vstack(Xs), np.vstack(Us), ep


def test_identification_skips_episode_boundaries() -> None:
    A, B, X, U, ep = _episodes(4, 1500)
    fit = identify(X, U, DT, episodes=ep)
    assert np.allclose(fit.A, A, atol=1e-10) and np.allclose(fit.B, B, atol=1e-10)
    joined = identify(X, U, DT)  # a jump between episodes counted as a transition
    assert np.abs(joined.A - A).max() > 1e-4


def test_a_learning_interval_never_spans_two_episodes() -> None:
    _, _, X, U, ep = _episodes(3, 900)
    t = np.concatenate([np.arange(900) * DT] * 3)  # time restarts in each episode
    kw = DataOptions(interval_frames=48, window="smooth", quadrature="trapezoid")
    whole = build_learning_data(t, X, U, kw, episodes=ep)
    parts = [build_learning_data(t[ep == i], X[ep == i], U[ep == i], kw) for i in range(3)]
    assert whole.n_intervals == sum(p.n_intervals for p in parts)
    assert np.allclose(whole.dxx, np.vstack([p.dxx for p in parts]), rtol=0, atol=1e-12)
    assert np.allclose(whole.ixx, np.concatenate([p.ixx for p in parts]), rtol=0, atol=1e-12)
    box = build_learning_data(t, X, U, DataOptions(interval_frames=60), episodes=ep)
    assert box.n_intervals == sum((900 - 2 - 60) // 60 + 1 for _ in range(3))
    with pytest.raises(AftcError, match="increase strictly"):
        build_learning_data(t, X, U, DataOptions(interval_frames=60))


def test_an_unflyable_condition_is_refused_before_flying(tmp_path) -> None:
    start = time.perf_counter()
    with pytest.raises(AftcError, match=r"predicted ground contact\) at t = \d"):
        trim_and_identify(
            FlightCondition("cvf", altitude_ft=1000.0),
            IdentifySettings(duration_s=120.0, episode_s=None),
            out=tmp_path / "b",
        )
    assert time.perf_counter() - start < 1.0
    assert not (tmp_path / "b").exists()


def test_short_episodes_make_a_low_condition_flyable() -> None:
    point = trim("cvf", 140.0, -3.5, 1000.0)
    streams = collect_streams(point, jacobian(point), 20.0, 10.0)
    assert streams.termination == "completed" and streams.episodes().max() == 1


@pytest.mark.slow
def test_multi_episode_exact_zoh_learns_k_to_1e_8() -> None:
    from aftc_jsb.learning import learn, model_based_gain, relative_gain_error

    A, B = approach_aircraft()
    Xs, Us = [], []
    for i in range(6):
        E = multisine(2400, B.shape[1], DT, seed=i)
        s = zoh_simulate(A, B, DT, E, x0=np.random.default_rng(i).normal(size=5))
        Xs.append(s.X)
        Us.append(s.U)
    X, U, ep = np.vstack(Xs), np.vstack(Us), np.repeat(np.arange(6), 2400)
    t = np.concatenate([np.arange(2400) * DT] * 6)
    Q = 10 * np.eye(5)
    data = build_learning_data(t, X, U, DataOptions(interval_frames=60), episodes=ep)
    for R, tol in ((np.eye(3), 1e-8), (0.01 * np.eye(3), 1e-7)):
        err = relative_gain_error(learn(data, Q, R).K, model_based_gain(A, B, Q, R)[0])
        assert err < tol, (R[0, 0], err)
    joined = build_learning_data(np.arange(t.size) * DT, X, U, DataOptions(interval_frames=60))
    K_ref = model_based_gain(A, B, Q, np.eye(3))[0]
    try:
        err = relative_gain_error(learn(joined, Q, np.eye(3)).K, K_ref)
    except AftcError:  # value iteration does not even converge on the joined data
        err = np.inf
    assert err > 1e-6  # intervals across the jumps between episodes spoil it


@pytest.mark.slow
def test_identify_cli_refuses_an_unflyable_condition_before_flying(tmp_path) -> None:
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "aftc_jsb.cli", "identify", "--aircraft", "F4N"]
    cmd += ["--altitude-ft", "1500", "--duration", "120", "--one-flight"]
    cmd += ["--out", str(tmp_path / "b")]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert res.returncode != 0
    assert "predicted ground contact) at t = " in res.stderr and "--episode-s" in res.stderr
    assert "Traceback" not in res.stderr
