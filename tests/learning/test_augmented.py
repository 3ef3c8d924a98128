"""Integral action, learning side: K_aug = [K_x, K_z] for [x; int dh] learned off-policy.

References are scipy's CARE on the augmented model [[A, 0], [C, 0]], [[B], [0]] (synthetic:
the known plant; shipped: the bundle's identified and Jacobian models).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.integrate import cumulative_trapezoid
from scipy.linalg import solve_continuous_are

from aftc_jsb.errors import AftcError
from aftc_jsb.learning import learn, relative_gain_error
from aftc_jsb.learning.augmented import (
    DEFAULT_Z_WEIGHT,
    augment_streams,
    augmented_model,
    default_augmented_q,
    integral_action_check,
    integrate_episodes,
    learn_augmented,
    split_gain,
)
from aftc_jsb.learning.settings import DataOptions
from aftc_jsb.learning.solve import Learner
from aftc_jsb.learning.synthetic import approach_aircraft, multisine, zoh_simulate
from aftc_jsb.plant.linearize import LinearModel
from aftc_jsb.sysid.streams import load

DT = 1.0 / 120.0
N_EP, FRAMES = 6, 2400  # six 20 s episodes
STATES = ("dv", "dalpha", "dq", "dtheta", "dh")


def care_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Independent reference K = R^-1 B^T P from scipy's CARE."""
    return np.linalg.solve(R, B.T @ solve_continuous_are(A, B, Q, R))


def augment(A: np.ndarray, B: np.ndarray, rows: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """[[A, 0], [C, 0]], [[B], [0]] built here, independently of the module."""
    q = len(rows)
    C = np.eye(A.shape[0])[rows]
    A_aug = np.block([[A, np.zeros((A.shape[0], q))], [C, np.zeros((q, q))]])
    return A_aug, np.vstack([B, np.zeros((q, B.shape[1]))])


@pytest.fixture(scope="module")
def episodes() -> dict:
    A, B = approach_aircraft()
    Xs, Us = [], []
    for i in range(N_EP):
        E = multisine(FRAMES, 3, DT, seed=i)
        s = zoh_simulate(A, B, DT, E, x0=np.random.default_rng(i).normal(size=5))
        Xs.append(s.X)
        Us.append(s.U)
    t = np.concatenate([np.arange(FRAMES) * DT] * N_EP)  # time restarts in each episode
    ep = np.repeat(np.arange(N_EP), FRAMES)
    return {"A": A, "B": B, "t": t, "X": np.vstack(Xs), "U": np.vstack(Us), "ep": ep}


@pytest.fixture(scope="module")
def shipped(shipped_bundle) -> dict:
    streams = load(shipped_bundle / "streams")
    models = {
        w: LinearModel.load_json(shipped_bundle / f"linear_model_{w}.json")
        for w in ("identified", "jacobian")
    }
    return {"streams": streams, "models": models}


# --------------------------------------------------------------------------- synthetic


@pytest.mark.parametrize(
    ("integrate", "r", "tol"),
    [(("dh",), 1.0, 1e-7), (("dh",), 0.01, 1e-6), (("dv", "dh"), 1.0, 1e-7)],
)
def test_exact_synthetic_gain_matches_augmented_care(
    episodes: dict, integrate: tuple, r: float, tol: float
) -> None:
    # measured: 1.2e-8 (dh, R = I), 1.5e-7 (dh, R = 0.01 I), 7.9e-9 (dv and dh, R = I); the base
    # learner on the same kind of data: 6e-9 and 5e-8 (tests/sysid/test_episodes.py)
    c = episodes
    R = r * np.eye(3)
    res = learn_augmented(
        (c["t"], c["X"], c["U"]),
        R=R,
        integrate=integrate,
        learner=Learner(data=DataOptions(interval_frames=60)),
        episodes=c["ep"],
    )
    q = len(integrate)
    A_aug, B_aug = augment(c["A"], c["B"], [STATES.index(s) for s in integrate])
    Q = np.diag([10.0] * 5 + [DEFAULT_Z_WEIGHT] * q)
    assert np.array_equal(res.Q, Q)
    err = relative_gain_error(res.K, care_gain(A_aug, B_aug, Q, R))
    assert err < tol, err
    assert res.K.shape == (3, 5 + q) and res.closed_loop_max_real < 0
    assert np.linalg.eigvals(A_aug - B_aug @ res.K).real.max() < 0
    rec = res.provenance["integral_action"]
    assert rec["integrated"] == list(integrate) and rec["episodes"] == N_EP
    assert res.state_names[5:] == tuple(f"int_{s}" for s in integrate)
    K_x, K_z = split_gain(res)
    assert K_x.shape == (3, 5) and K_z.shape == (3, q)


def test_corrected_z_is_what_makes_it_exact(episodes: dict) -> None:
    # a trapezoid z is off by (h^2/12) C A (x_k - x_0): a linear plant again, O(h^2) away
    c = episodes
    A_aug, B_aug = augment(c["A"], c["B"], [4])
    Q, R = default_augmented_q(5, 1), np.eye(3)
    K_ref = care_gain(A_aug, B_aug, Q, R)
    errs = {}
    for quad in ("corrected", "trapezoid"):
        aug = augment_streams((c["t"], c["X"], c["U"]), episodes=c["ep"], quadrature=quad)
        data = aug.learning_data(DataOptions(interval_frames=60))
        K = learn(data, Q, R).K  # the learner: corrected
        errs[quad] = relative_gain_error(K, K_ref)
    assert errs["corrected"] < 1e-7 and errs["trapezoid"] > 20 * errs["corrected"], errs


# --------------------------------------------------------------------------- shipped streams


def test_shipped_streams_gain_is_near_the_augmented_riccati_gains(shipped: dict) -> None:
    res = learn_augmented(shipped["streams"])  # pipeline settings, Q_aug = diag(10 I5, 1), R = I
    errs = {}
    for which, model in shipped["models"].items():
        A_aug, B_aug = augmented_model(model.a, model.b)
        errs[which] = relative_gain_error(res.K, care_gain(A_aug, B_aug, res.Q, res.R))
        assert np.linalg.eigvals(A_aug - B_aug @ res.K).real.max() < 0, which
    print(f"augmented gain error: identified {errs['identified']:.4f}, jac {errs['jacobian']:.4f}")
    # measured: 0.23 % vs the identified model's augmented CARE gain, 0.25 % vs the Jacobian's
    assert errs["identified"] < 0.01 and errs["jacobian"] < 0.01, errs
    rec = res.provenance["integral_action"]
    assert rec["units"] == {"int_dh": "m s"} and rec["z_quadrature"] == "trapezoid"
    cond = rec["conditioning"]  # measured: 104 (54 without z), z's own content 0.085
    assert cond["condition_number"] < 1e3 and cond["z_residual_min_sv"] > 0.05, cond
    # the data show z' = dh (up to the smooth window's (pi/48)^2/3 = 1.4e-3 scale bias)
    assert rec["implied_integrator"]["z_row_error"] < 0.01
    assert rec["implied_integrator"]["z_column_max"] < 0.01


def test_augmented_shipped_model_is_stabilisable(shipped: dict) -> None:
    for model in shipped["models"].values():
        for integrate in (("dh",), ("dv", "dh")):
            k = 5 + len(integrate)
            check = integral_action_check(model.a, model.b, integrate)
            assert check["controllability_rank"] == k and check["stabilisable"]
            assert check["zero_at_origin_rank"] == k  # no transmission zero at s = 0


# --------------------------------------------------------------------------- episodes


def _two_episode_frame(n0: int = 900, n1: int = 600) -> pd.DataFrame:
    """Two episodes, time restarting at 0, dh = a sinusoid plus an offset in each."""
    rng = np.random.default_rng(0)
    rows = []
    for i, (n, w, ph, off) in enumerate(((n0, 0.7, 0.3, 0.2), (n1, 1.9, -1.0, -0.5))):
        t = np.arange(n) * DT
        f = {"t": t, "episode": np.full(n, i)}
        f.update({f"x_{s}": rng.normal(size=n) for s in STATES})
        f["x_dh"] = np.sin(w * t + ph) + off
        f.update({f"u_{s}": rng.normal(size=n) for s in ("de", "dc", "dp")})
        rows.append(pd.DataFrame(f))
    return pd.concat(rows, ignore_index=True)


def test_z_restarts_at_every_episode_boundary() -> None:
    df = _two_episode_frame()
    ep = df["episode"].to_numpy()
    starts = [0, int(np.flatnonzero(ep == 1)[0])]
    trap = augment_streams(df, ("dh", "dv"), quadrature="trapezoid")
    corr = augment_streams(df, ("dh",))
    assert trap.state_names[-2:] == ("int_dh", "int_dv")
    assert trap.units["int_dh"] == "m s" and trap.units["int_dv"] == "m"
    for z in (trap.Z, corr.Z):
        assert np.all(z[starts] == 0.0)
    for i, (w, ph, off) in enumerate(((0.7, 0.3, 0.2), (1.9, -1.0, -0.5))):
        sel = ep == i
        t, dh = df["t"].to_numpy()[sel], df["x_dh"].to_numpy()[sel]
        assert np.allclose(trap.Z[sel, 0], cumulative_trapezoid(dh, t, initial=0), atol=1e-12)
        assert abs(trap.Z[sel, 0][-1] - np.trapezoid(dh, t)) < 1e-12
        exact = (np.cos(ph) - np.cos(w * t + ph)) / w + off * t
        assert np.abs(corr.Z[sel, 0] - exact).max() < 1e-9  # O(h^4)
        assert np.abs(trap.Z[sel, 0] - exact).max() > 1e-7  # O(h^2)
    changed = df.copy()
    changed.loc[ep == 0, "x_dh"] += 5.0  # the first episode cannot leak into the second
    again = augment_streams(changed, ("dh",))
    assert np.array_equal(again.Z[ep == 1], corr.Z[ep == 1])
    with pytest.raises(AftcError, match="increase strictly"):  # one trajectory: t goes back
        integrate_episodes(df["t"], df["x_dh"])


# --------------------------------------------------------------------------- refusals


def test_unknown_integral_state_is_named_before_any_work() -> None:
    empty = pd.DataFrame({"t": []})  # no data at all: the name check must come first
    for call in (
        lambda: augment_streams(empty, ("dx",)),
        lambda: learn_augmented(empty, integrate=("dx",)),
    ):
        with pytest.raises(AftcError) as err:
            call()
        msg = str(err.value)
        assert "'dx'" in msg and "available: dv, dalpha, dq, dtheta, dh" in msg
        assert "\n" not in msg
    with pytest.raises(AftcError, match="names no state"):
        augment_streams(empty, ())
    with pytest.raises(AftcError, match="twice"):
        augment_streams(empty, ("dh", "dh"))


def test_q_of_the_wrong_size_is_named(episodes: dict) -> None:
    empty = pd.DataFrame({"t": []})
    with pytest.raises(AftcError, match=r"Q_aug must be 6x6 .*int_dh.*got shape \(5, 5\)"):
        learn_augmented(empty, 10 * np.eye(5))
    with pytest.raises(AftcError, match=r"Q_aug must be 7x7 .*int_dv, int_dh"):
        learn_augmented(empty, np.eye(6), integrate=("dv", "dh"))
    with pytest.raises(AftcError, match="int_dh no weight"):
        learn_augmented(empty, np.diag([10.0] * 5 + [0.0]))
    with pytest.raises(AftcError, match="R must be 3x3"):
        learn_augmented(empty, None, np.eye(2))
