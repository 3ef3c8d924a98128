"""Off-policy learning of K_t = R^-1 B^T P_t (20) against scipy's CARE on known linear plants.

Data come from the package's exact zero-order-hold simulation (``aftc_jsb.learning.synthetic``:
expm of [[A, B], [0, 0]]) at 120 Hz with a multisine exploration held per frame, optionally under
a behaviour feedback.
"""

from __future__ import annotations

import json

import control
import numpy as np
import pandas as pd
import pytest
from scipy.linalg import solve_continuous_are

from aftc_jsb.errors import AftcError
from aftc_jsb.learning import (
    LearnResult,
    LearnSettings,
    build_learning_data,
    learn,
    learning_data_from_integrals,
    load_json,
    model_based_gain,
    relative_gain_error,
    streams_arrays,
    validate_weights,
)
from aftc_jsb.learning.data import IntervalIntegrals
from aftc_jsb.learning.settings import DataOptions
from aftc_jsb.learning.synthetic import (
    approach_aircraft,
    exact_frame_integrals,
    multisine,
    random_unstable,
    zoh_simulate,
)

DT = 1.0 / 120.0
N_FRAMES = 7201  # 60 s


def care_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Independent reference K = R^-1 B^T P from scipy's CARE."""
    return np.linalg.solve(R, B.T @ solve_continuous_are(A, B, Q, R))


Q10 = 10.0 * np.eye(5)
R1 = np.eye(3)


@pytest.fixture(scope="module")
def aircraft_case() -> dict:
    A, B = approach_aircraft()
    Kb = 0.5 * care_gain(A, B, np.eye(5), np.eye(3))
    t, X, U = zoh_simulate(A, B, DT, multisine(N_FRAMES, 3, DT), Kb)
    return {"A": A, "B": B, "Kb": Kb, "t": t, "X": X, "U": U, "data": build_learning_data(t, X, U)}


@pytest.fixture(scope="module")
def random_case() -> dict:
    A, B = random_unstable()
    assert np.linalg.eigvals(A).real.max() > 0.3  # three unstable eigenvalues
    Kb = care_gain(A, B, np.eye(5), np.eye(3))
    t, X, U = zoh_simulate(A, B, DT, multisine(N_FRAMES, 3, DT, seed=1), Kb)
    return {"A": A, "B": B, "Kb": Kb, "t": t, "X": X, "U": U, "data": build_learning_data(t, X, U)}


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
    trap = build_learning_data(c["t"], c["X"], c["U"], DataOptions(quadrature="trapezoid"))
    e_trap = relative_gain_error(learn(trap, Q10, R1).K, ref)
    e_corr = relative_gain_error(learn(c["data"], Q10, R1).K, ref)
    assert 1e-6 < e_trap < 1e-3
    assert e_corr < e_trap / 50


def test_smooth_window_is_exact_too(random_case: dict) -> None:
    c = random_case
    options = DataOptions(window="smooth", interval_frames=120, stride_frames=30)
    data = build_learning_data(c["t"], c["X"], c["U"], options)
    ref = care_gain(c["A"], c["B"], Q10, R1)
    assert relative_gain_error(learn(data, Q10, R1).K, ref) < 1e-5


def test_exact_interval_integrals_give_machine_precision(random_case: dict) -> None:
    c = random_case
    fxx, fxu = exact_frame_integrals(c["A"], c["B"], DT, c["X"], c["U"])
    L = 60
    a = np.arange(0, N_FRAMES - 1 - L, L)
    b = a + L
    cxx = np.concatenate([np.zeros((1, 5, 5)), np.cumsum(fxx, axis=0)])
    cxu = np.concatenate([np.zeros((1, 5, 3)), np.cumsum(fxu, axis=0)])
    data = learning_data_from_integrals(
        IntervalIntegrals(
            c["X"][a], c["X"][b], cxx[b] - cxx[a], cxu[b] - cxu[a], c["t"][b] - c["t"][a]
        )
    )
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
    t, X, U = zoh_simulate(A, B, DT, multisine(N_FRAMES, 3, DT), Kb, d=d)
    ref = care_gain(A, B, Q10, R1)
    without = learn(build_learning_data(t, X, U, DataOptions(affine=False)), Q10, R1)
    with_aff = learn(build_learning_data(t, X, U), Q10, R1)
    assert relative_gain_error(without.K, ref) > 0.05
    assert relative_gain_error(with_aff.K, ref) < 1e-5
    assert with_aff.offset is not None and np.allclose(with_aff.offset, d, atol=1e-6)
    assert without.offset is None


# --------------------------------------------------------------------------- validation


def test_unexcited_input_is_named(aircraft_case: dict) -> None:
    A, B = aircraft_case["A"], aircraft_case["B"]
    E = multisine(N_FRAMES, 3, DT)
    E[:, 1] = 0.0
    t, X, U = zoh_simulate(A, B, DT, E)
    with pytest.raises(AftcError) as err:
        build_learning_data(t, X, U)
    msg = str(err.value)
    assert "rank 30 < 35" in msg and "condition number" in msg and "u_dc" in msg
    assert "\n" not in msg


def test_constant_input_is_named_with_affine(aircraft_case: dict) -> None:
    E = multisine(N_FRAMES, 3, DT)
    E[:, 2] = 0.4  # throttle held: collinear with the affine columns
    t, X, U = zoh_simulate(aircraft_case["A"], aircraft_case["B"], DT, E)  # open loop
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
def test_bad_weights_are_named(
    Q: np.ndarray, R: np.ndarray, pattern: str, random_case: dict
) -> None:
    with pytest.raises(AftcError, match=pattern):
        learn(random_case["data"], Q, R)


def test_psd_q_accepted() -> None:
    Q, R = validate_weights(np.diag([1.0, 0, 0, 0, 2.0]), 0.5, 5, 3)
    assert np.allclose(R, 0.5 * np.eye(3)) and Q[0, 0] == 1.0


def test_too_short_streams(random_case: dict) -> None:
    c = random_case
    with pytest.raises(AftcError, match="intervals"):
        build_learning_data(
            c["t"][:200], c["X"][:200], c["U"][:200], DataOptions(interval_frames=10)
        )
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
    smooth = learn(
        build_learning_data(
            c["t"],
            Xn,
            Un,
            DataOptions(
                window="smooth", quadrature="trapezoid", interval_frames=120, stride_frames=30
            ),
        ),
        Q10,
        R1,
    )
    # measured over noise seeds 0-9: box 1.8-10 %, smooth window 0.14-1.2 %
    assert relative_gain_error(box.K, ref) < 0.15
    assert relative_gain_error(smooth.K, ref) < 0.03


def test_general_dimensions_n4_m2() -> None:
    rng = np.random.default_rng(11)
    A, B = 0.7 * rng.normal(size=(4, 4)), rng.normal(size=(4, 2))
    Kb = care_gain(A, B, np.eye(4), np.eye(2))
    t, X, U = zoh_simulate(A, B, DT, multisine(N_FRAMES, 2, DT, seed=4), Kb)
    data = build_learning_data(t, X, U, DataOptions(window="smooth"))
    Q, R = np.diag([1.0, 2.0, 3.0, 4.0]), np.diag([0.5, 2.0])
    res = learn(data, Q, R)
    assert res.K.shape == (2, 4) and res.rank_needed == 10 + 8 + 4 + 8
    assert res.state_names == ("x1", "x2", "x3", "x4") and res.units == {}
    assert relative_gain_error(res.K, care_gain(A, B, Q, R)) < 1e-5


# --------------------------------------------------------------------------- python-control


@pytest.mark.parametrize("plant", ["aircraft", "random"])
@pytest.mark.parametrize("r", [1.0, 0.01])
def test_model_based_gain_matches_python_control_lqr(plant: str, r: float) -> None:
    A, B = approach_aircraft() if plant == "aircraft" else random_unstable()
    R = r * np.eye(3)
    K, P = model_based_gain(A, B, Q10, R)
    K_ct, P_ct, E_ct = control.lqr(A, B, Q10, R)
    assert relative_gain_error(K, K_ct) < 1e-9
    assert np.allclose(P, P_ct, rtol=1e-9, atol=1e-9 * np.abs(P).max())
    cl = np.sort_complex(np.linalg.eigvals(A - B @ K))
    assert np.allclose(cl, np.sort_complex(E_ct), rtol=1e-8, atol=1e-10)


def test_synthetic_streams_step_as_python_control_zoh() -> None:
    A, B = random_unstable()
    Kb = care_gain(A, B, np.eye(5), np.eye(3))
    t, X, U = zoh_simulate(A, B, DT, multisine(600, 3, DT), Kb)
    sysd = control.c2d(control.ss(A, B, np.eye(5), np.zeros((5, 3))), DT, "zoh")
    assert np.allclose(X[1:], X[:-1] @ sysd.A.T + U[:-1] @ sysd.B.T, rtol=0, atol=1e-12)
    assert np.allclose(U, multisine(600, 3, DT) - X @ Kb.T, rtol=0, atol=1e-15)
    assert np.allclose(np.diff(t), DT)


# --------------------------------------------------------------------------- settings


def test_settings_defaults_round_trip_and_refusals() -> None:
    st = LearnSettings()
    assert (st.tol("vi"), st.max_iter("vi"), st.tol("pi"), st.max_iter("pi")) == (
        1e-11,
        20000,
        1e-12,
        50,
    )
    assert (st.safety, st.decay_k0, st.decay_alpha, st.p_bound, st.refresh, st.mono_rtol) == (
        0.9,
        2000.0,
        0.51,
        None,
        10,
        1e-4,
    )
    back = LearnSettings.from_dict(json.loads(json.dumps(st.replace("pi", tol=1e-10).to_dict())))
    assert back == LearnSettings(pi_tol=1e-10)
    for kwargs, pattern in [
        ({"vi_tol": -1.0}, "vi_tol must be > 0"),
        ({"vi_max_iter": 2.5}, "vi_max_iter must be an integer"),
        ({"refresh": True}, "refresh must be an integer"),
        ({"decay_alpha": 0.4}, r"decay_alpha must be in \(0.5, 1\]"),
        ({"p_bound": float("nan")}, "p_bound must be finite"),
    ]:
        with pytest.raises(AftcError, match=pattern):
            LearnSettings(**kwargs)
    with pytest.raises(AftcError, match="unknown key.*newton_tol"):
        LearnSettings.from_dict({"newton_tol": 1.0})


def test_learn_keywords_and_settings_agree(random_case: dict) -> None:
    data = random_case["data"]
    changed = LearnSettings().replace("vi", tol=1e-9, safety=0.8)
    assert changed == LearnSettings(vi_tol=1e-9, safety=0.8)
    a = learn(data, Q10, R1, settings=changed)
    b = learn(data, Q10, R1, settings=LearnSettings(vi_tol=1e-9, safety=0.8))
    assert np.array_equal(a.K, b.K) and a.iterations == b.iterations
    with pytest.raises(AftcError, match="value iteration did not converge.*vi_max_iter"):
        learn(data, Q10, R1, settings=LearnSettings(vi_max_iter=5))
    with pytest.raises(AftcError, match="policy iteration did not converge.*pi_max_iter"):
        learn(data, Q10, R1, "pi", random_case["Kb"], settings=LearnSettings(pi_max_iter=1))
    with pytest.raises(AftcError, match="unknown key.*tolerance"):
        LearnSettings().replace(tolerance=1e-9)
