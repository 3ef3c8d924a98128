"""Off-policy learning of K_t = R^-1 B^T P_t (20) against scipy's CARE on known linear plants.

Data come from an exact zero-order-hold simulation (expm of [[A, B], [0, 0]]) at 120 Hz with a
multisine exploration held per frame, optionally under a behaviour feedback.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from scipy.linalg import expm, solve_continuous_are

from aftc_jsb.errors import AftcError
from aftc_jsb.learning.core import (
    LearnResult,
    build_learning_data,
    learn,
    learning_data_from_integrals,
    load_json,
    model_based_gain,
    relative_gain_error,
    streams_arrays,
    validate_weights,
)

DT = 1.0 / 120.0
N_FRAMES = 7201  # 60 s
D2R = np.pi / 180.0


def approach_aircraft() -> tuple[np.ndarray, np.ndarray]:
    """Longitudinal final-approach-like model: x = [dv m/s, dalpha, dq, dtheta deg, dh m].

    Short period (-0.95 +/- 1.39j), lightly damped phugoid, and an integrating height (eigenvalue
    exactly 0), u = [de deg, dc deg, dp %].
    """
    A = np.array([
        [-0.04, 0.10, 0.0, -9.81 * D2R, 0.0],
        [-0.20, -0.70, 1.0, 0.0, 0.0],
        [0.01, -2.0, -1.2, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0, 0.0],
        [-0.061, -70 * D2R, 0.0, 70 * D2R, 0.0],
    ])
    B = np.array([
        [0.0, -0.01, 0.05],
        [-0.05, -0.40, -0.01],
        [-2.5, 0.3, 0.02],
        [0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0],
    ])
    return A, B


def random_unstable(seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Seeded random 5x3 plant with three unstable eigenvalues."""
    rng = np.random.default_rng(seed)
    A = 0.8 * rng.normal(size=(5, 5))
    B = rng.normal(size=(5, 3))
    assert np.linalg.eigvals(A).real.max() > 0.3
    return A, B


def care_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Independent reference K = R^-1 B^T P from scipy's CARE."""
    return np.linalg.solve(R, B.T @ solve_continuous_are(A, B, Q, R))


def multisine(n_frames: int, m: int, seed: int = 0, wmin: float = 0.3, wmax: float = 25.0,
              n_sines: int = 8, amp: float = 1.0) -> np.ndarray:
    """Sum of sinusoids per input (log-spread frequencies below 30 rad/s, random phases)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames) * DT
    E = np.zeros((n_frames, m))
    for j in range(m):
        w = np.exp(rng.uniform(np.log(wmin), np.log(wmax), n_sines))
        ph = rng.uniform(0.0, 2.0 * np.pi, n_sines)
        E[:, j] = amp * np.sin(np.outer(t, w) + ph).sum(axis=1) / np.sqrt(n_sines)
    return E


def zoh_simulate(A: np.ndarray, B: np.ndarray, E: np.ndarray, Kb: np.ndarray | None = None,
                 d: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact ZOH simulation of x' = A x + B u + d, u_k = E_k - Kb x_k held over each frame."""
    n, m = B.shape
    F = np.zeros((n + m + 1, n + m + 1))
    F[:n, :n], F[:n, n:n + m] = A, B
    if d is not None:
        F[:n, n + m] = d
    M = expm(F * DT)
    Phi, Gam, Gd = M[:n, :n], M[:n, n:n + m], M[:n, n + m]
    X, U = np.zeros((E.shape[0], n)), np.zeros_like(E)
    x = np.zeros(n)
    for k in range(E.shape[0]):
        X[k] = x
        U[k] = E[k] - (Kb @ x if Kb is not None else 0.0)
        x = Phi @ x + Gam @ U[k] + Gd
    return np.arange(E.shape[0]) * DT, X, U


def exact_frame_integrals(A: np.ndarray, B: np.ndarray, X: np.ndarray,
                          U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact per-frame int x x^T and int x u^T (u held) from expm of the Kronecker generator."""
    n, m = B.shape
    q = n + m
    F = np.zeros((q, q))
    F[:n, :n], F[:n, n:] = A, B
    FF = np.kron(F, np.eye(q)) + np.kron(np.eye(q), F)
    big = np.zeros((2 * q * q, 2 * q * q))
    big[: q * q, : q * q], big[: q * q, q * q:] = FF, np.eye(q * q)
    Psi = expm(big * DT)[: q * q, q * q:]
    Z = np.hstack([X[:-1], U[:-1]])
    IZZ = ((Z[:, :, None] * Z[:, None, :]).reshape(len(Z), q * q) @ Psi.T).reshape(-1, q, q)
    return IZZ[:, :n, :n], IZZ[:, :n, n:]


Q10 = 10.0 * np.eye(5)
R1 = np.eye(3)


@pytest.fixture(scope="module")
def aircraft_case() -> dict:
    A, B = approach_aircraft()
    Kb = 0.5 * care_gain(A, B, np.eye(5), np.eye(3))
    t, X, U = zoh_simulate(A, B, multisine(N_FRAMES, 3), Kb)
    return {"A": A, "B": B, "Kb": Kb, "t": t, "X": X, "U": U,
            "data": build_learning_data(t, X, U)}


@pytest.fixture(scope="module")
def random_case() -> dict:
    A, B = random_unstable()
    Kb = care_gain(A, B, np.eye(5), np.eye(3))
    t, X, U = zoh_simulate(A, B, multisine(N_FRAMES, 3, seed=1), Kb)
    return {"A": A, "B": B, "Kb": Kb, "t": t, "X": X, "U": U,
            "data": build_learning_data(t, X, U)}


@pytest.fixture(scope="module", params=["aircraft", "random"])
def case(request: pytest.FixtureRequest, aircraft_case: dict, random_case: dict) -> dict:
    return aircraft_case if request.param == "aircraft" else random_case


# --------------------------------------------------------------------------- accuracy


def test_vi_recovers_care_gain(case: dict) -> None:
    res = learn(case["data"], Q10, R1)  # VI is the default
    assert res.method == "vi" and res.converged
    assert relative_gain_error(res.K, care_gain(case["A"], case["B"], Q10, R1)) < 1e-5
    assert res.rank == res.rank_needed and res.n_intervals >= 60
    assert len(res.history) == res.iterations == len(res.residuals)
    assert res.closed_loop_max_real < 0


def test_pi_from_stabilising_k0_recovers_care_gain(case: dict) -> None:
    res = learn(case["data"], Q10, R1, method="pi", K0=case["Kb"])
    assert res.converged and res.iterations < 20
    assert relative_gain_error(res.K, care_gain(case["A"], case["B"], Q10, R1)) < 1e-5
    # Kleinman: P_k decreases monotonically; the steps shrink quadratically at the end
    assert res.history[-1] < 1e-8 * np.linalg.norm(res.P)


def test_relearn_for_small_r_from_same_data(case: dict) -> None:
    R = 0.01 * np.eye(3)
    ref = care_gain(case["A"], case["B"], Q10, R)
    assert relative_gain_error(learn(case["data"], Q10, R).K, ref) < 1e-5
    assert relative_gain_error(learn(case["data"], Q10, R, "pi", case["Kb"]).K, ref) < 1e-5


def test_corrected_quadrature_beats_trapezoid(random_case: dict) -> None:
    c = random_case
    ref = care_gain(c["A"], c["B"], Q10, R1)
    trap = build_learning_data(c["t"], c["X"], c["U"], quadrature="trapezoid")
    e_trap = relative_gain_error(learn(trap, Q10, R1).K, ref)
    e_corr = relative_gain_error(learn(c["data"], Q10, R1).K, ref)
    assert 1e-6 < e_trap < 1e-3
    assert e_corr < e_trap / 50


def test_smooth_window_is_exact_too(random_case: dict) -> None:
    c = random_case
    data = build_learning_data(c["t"], c["X"], c["U"], window="smooth", interval_frames=120,
                               stride_frames=30)
    ref = care_gain(c["A"], c["B"], Q10, R1)
    assert relative_gain_error(learn(data, Q10, R1).K, ref) < 1e-5


def test_exact_interval_integrals_give_machine_precision(random_case: dict) -> None:
    c = random_case
    fxx, fxu = exact_frame_integrals(c["A"], c["B"], c["X"], c["U"])
    L = 60
    a = np.arange(0, N_FRAMES - 1 - L, L)
    b = a + L
    cxx = np.concatenate([np.zeros((1, 5, 5)), np.cumsum(fxx, axis=0)])
    cxu = np.concatenate([np.zeros((1, 5, 3)), np.cumsum(fxu, axis=0)])
    data = learning_data_from_integrals(c["X"][a], c["X"][b], cxx[b] - cxx[a], cxu[b] - cxu[a],
                                        None, c["t"][b] - c["t"][a])
    ref = care_gain(c["A"], c["B"], Q10, R1)
    assert relative_gain_error(learn(data, Q10, R1).K, ref) < 1e-9
    assert relative_gain_error(learn(data, Q10, R1, "pi", c["Kb"]).K, ref) < 1e-9


# --------------------------------------------------------------------------- refusals


def test_vi_succeeds_where_pi_from_zero_is_refused(random_case: dict) -> None:
    data = random_case["data"]
    with pytest.raises(AftcError, match="not stabilising"):
        learn(data, Q10, R1, method="pi", K0=np.zeros((3, 5)))
    ref = care_gain(random_case["A"], random_case["B"], Q10, R1)
    assert relative_gain_error(learn(data, Q10, R1).K, ref) < 1e-5


def test_pi_from_zero_refused_at_integrating_height(aircraft_case: dict) -> None:
    # A has an eigenvalue exactly at 0: the policy-evaluation equation is singular for K0 = 0
    with pytest.raises(AftcError, match="not stabilising"):
        learn(aircraft_case["data"], Q10, R1, method="pi", K0=np.zeros((3, 5)))


def test_pi_needs_k0_of_right_shape(random_case: dict) -> None:
    with pytest.raises(AftcError, match="K0"):
        learn(random_case["data"], Q10, R1, method="pi")
    with pytest.raises(AftcError, match="3x5"):
        learn(random_case["data"], Q10, R1, method="pi", K0=np.zeros((5, 3)))
    with pytest.raises(AftcError, match="method"):
        learn(random_case["data"], Q10, R1, method="newton")


# --------------------------------------------------------------------------- affine term


def test_affine_term_absorbs_constant_offset() -> None:
    A, B = approach_aircraft()
    Kb = 0.5 * care_gain(A, B, np.eye(5), np.eye(3))
    d = B @ np.array([0.0, 0.0, 1.0])  # logged throttle reads 1 % below what acts
    t, X, U = zoh_simulate(A, B, multisine(N_FRAMES, 3), Kb, d=d)
    ref = care_gain(A, B, Q10, R1)
    without = learn(build_learning_data(t, X, U, affine=False), Q10, R1)
    with_aff = learn(build_learning_data(t, X, U), Q10, R1)
    assert relative_gain_error(without.K, ref) > 0.05
    assert relative_gain_error(with_aff.K, ref) < 1e-5
    assert with_aff.offset is not None and np.allclose(with_aff.offset, d, atol=1e-6)
    assert without.offset is None


# --------------------------------------------------------------------------- validation


def test_unexcited_input_is_named(aircraft_case: dict) -> None:
    A, B = aircraft_case["A"], aircraft_case["B"]
    E = multisine(N_FRAMES, 3)
    E[:, 1] = 0.0
    t, X, U = zoh_simulate(A, B, E)
    with pytest.raises(AftcError) as err:
        build_learning_data(t, X, U)
    msg = str(err.value)
    assert "rank 30 < 35" in msg and "condition number" in msg and "u_dc" in msg
    assert "\n" not in msg


def test_constant_input_is_named_with_affine(aircraft_case: dict) -> None:
    E = multisine(N_FRAMES, 3)
    E[:, 2] = 0.4  # throttle held: collinear with the affine columns
    t, X, U = zoh_simulate(aircraft_case["A"], aircraft_case["B"], E)  # open loop
    with pytest.raises(AftcError, match=r"rank \d+ < 35.*u_dp"):
        build_learning_data(t, X, U)


def test_nan_row_reports_index(random_case: dict) -> None:
    X = random_case["X"].copy()
    X[1234, 2] = np.nan
    with pytest.raises(AftcError, match="row 1234"):
        build_learning_data(random_case["t"], X, random_case["U"])
    U = random_case["U"].copy()
    U[77, 0] = np.inf
    with pytest.raises(AftcError, match="U has NaN/inf at row 77"):
        build_learning_data(random_case["t"], random_case["X"], U)


@pytest.mark.parametrize(
    ("Q", "R", "pattern"),
    [
        (np.triu(np.ones((5, 5))), R1, "Q must be symmetric"),
        (np.diag([1.0, 1, 1, 1, -1]), R1, "Q must be positive semidefinite"),
        (np.eye(4), R1, "Q must be 5x5"),
        (Q10, np.diag([1.0, 1.0, 0.0]), "R must be positive definite"),
        (Q10, np.array([[1.0, 2.0, 0], [0, 1, 0], [0, 0, 1]]), "R must be symmetric"),
        (Q10, np.eye(2), "R must be 3x3"),
        (np.full((5, 5), np.nan), R1, "Q has NaN"),
    ],
)
def test_bad_weights_are_named(Q: np.ndarray, R: np.ndarray, pattern: str,
                               random_case: dict) -> None:
    with pytest.raises(AftcError, match=pattern):
        learn(random_case["data"], Q, R)


def test_psd_q_accepted() -> None:
    Q, R = validate_weights(np.diag([1.0, 0, 0, 0, 2.0]), 0.5, 5, 3)
    assert np.allclose(R, 0.5 * np.eye(3)) and Q[0, 0] == 1.0


def test_too_short_streams(random_case: dict) -> None:
    c = random_case
    with pytest.raises(AftcError, match="intervals"):
        build_learning_data(c["t"][:200], c["X"][:200], c["U"][:200], interval_frames=10)
    with pytest.raises(AftcError, match="increase"):
        build_learning_data(c["t"][::-1], c["X"], c["U"])


# --------------------------------------------------------------------------- streams, JSON


def test_dataframe_streams_match_arrays(random_case: dict) -> None:
    c = random_case
    states, inputs = ("dv", "dalpha", "dq", "dtheta", "dh"), ("de", "dc", "dp")
    df = pd.DataFrame({"t": c["t"]})
    for i, s in enumerate(states):
        df[f"x_{s}"] = c["X"][:, i]
    for j, s in enumerate(inputs):
        df[f"u_{s}"] = c["U"][:, j]
    t, X, U = streams_arrays(df, states, inputs)
    assert np.array_equal(X, c["X"]) and np.array_equal(U, c["U"])
    res = learn(build_learning_data(df, provenance={"streams": "mem"}), Q10, R1)
    assert np.allclose(res.K, learn(c["data"], Q10, R1).K, rtol=0, atol=1e-12)
    assert res.provenance["streams"] == "mem" and res.units["dp"] == "%"
    with pytest.raises(AftcError, match="u_dc"):
        streams_arrays(df.drop(columns=["u_dc"]), states, inputs)
    df.loc[42, "x_dq"] = np.nan
    with pytest.raises(AftcError, match="row 42.*x_dq"):
        streams_arrays(df, states, inputs)


def test_json_round_trip(tmp_path, random_case: dict) -> None:
    res = learn(random_case["data"], Q10, R1, provenance={"streams": "x.parquet"})
    path = tmp_path / "gain.json"
    res.save_json(path)
    assert [p.name for p in tmp_path.iterdir()] == ["gain.json"]  # no temp file left
    back = load_json(path)
    for f in ("K", "P", "Q", "R", "offset"):
        assert np.array_equal(getattr(back, f), getattr(res, f))
    assert back.history == res.history and back.residuals == res.residuals
    assert back.state_names == res.state_names and back.units == res.units
    assert back.provenance == res.provenance and back.rank == res.rank
    assert LearnResult.from_dict(json.loads(path.read_text())).method == "vi"
    with pytest.raises(AftcError, match="lacks"):
        LearnResult.from_dict({"K": [[1.0]]})


def test_model_based_gain_and_error_helper() -> None:
    A, B = random_unstable()
    K, P = model_based_gain(A, B, Q10, R1)
    assert np.allclose(K, care_gain(A, B, Q10, R1))
    assert relative_gain_error(K, K) == 0.0
    with pytest.raises(AftcError, match="shapes"):
        relative_gain_error(K, K.T)


# --------------------------------------------------------------------------- noise


def test_one_percent_measurement_noise(random_case: dict) -> None:
    c = random_case
    ref = care_gain(c["A"], c["B"], Q10, R1)
    rng = np.random.default_rng(7)
    Xn = c["X"] + 0.01 * c["X"].std(axis=0) * rng.normal(size=c["X"].shape)
    Un = c["U"] + 0.01 * c["U"].std(axis=0) * rng.normal(size=c["U"].shape)
    box = learn(build_learning_data(c["t"], Xn, Un), Q10, R1)
    smooth = learn(build_learning_data(c["t"], Xn, Un, window="smooth", quadrature="trapezoid",
                                       interval_frames=120, stride_frames=30), Q10, R1)
    # measured over noise seeds 0-9: box 1.8-10 %, smooth window 0.14-1.2 %
    assert relative_gain_error(box.K, ref) < 0.15
    assert relative_gain_error(smooth.K, ref) < 0.03


def test_general_dimensions_n4_m2() -> None:
    rng = np.random.default_rng(11)
    A, B = 0.7 * rng.normal(size=(4, 4)), rng.normal(size=(4, 2))
    Kb = care_gain(A, B, np.eye(4), np.eye(2))
    t, X, U = zoh_simulate(A, B, multisine(N_FRAMES, 2, seed=4), Kb)
    data = build_learning_data(t, X, U, window="smooth")
    Q, R = np.diag([1.0, 2.0, 3.0, 4.0]), np.diag([0.5, 2.0])
    res = learn(data, Q, R)
    assert res.K.shape == (2, 4) and res.rank_needed == 10 + 8 + 4 + 8
    assert res.state_names == ("x1", "x2", "x3", "x4") and res.units == {}
    assert relative_gain_error(res.K, care_gain(A, B, Q, R)) < 1e-5
