"""Identification on exact zero-order-hold data from known continuous linear systems."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.linalg as sla

from aftc_jsb.errors import AftcError
from aftc_jsb.paper import Channels
from aftc_jsb.sysid.excitation import MultisineSpec, generate
from aftc_jsb.sysid.identify import FitSettings, IdentifiedModel, identify, zoh_discretize

DT = 1.0 / 120.0
N = 7200  # 60 s
SP_WN, SP_ZETA, PH_WN, PH_ZETA = 1.4, 0.45, 0.2, 0.08


def _rel(M_id: np.ndarray, M: np.ndarray) -> float:
    return float(np.linalg.norm(M_id - M) / np.linalg.norm(M))


def _pair(wn: float, zeta: float) -> np.ndarray:
    s, wd = -zeta * wn, wn * np.sqrt(1.0 - zeta**2)
    return np.array([[s, wd], [-wd, s]])


def _approach(phugoid: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """5x3 approach-like system: short period, phugoid, integrating height (A e_h = 0)."""
    ph = _pair(PH_WN, PH_ZETA) if phugoid is None else phugoid
    J = sla.block_diag(ph, _pair(SP_WN, SP_ZETA), np.zeros((1, 1)))
    P = np.eye(5)[:, [0, 3, 1, 2, 4]]  # phugoid in (dv, dtheta), short period in (dalpha, dq)
    V = np.eye(5) + 0.3 * np.random.default_rng(7).standard_normal((5, 5))
    V[:, 4] = np.eye(5)[4]
    A = V @ P @ J @ P.T @ np.linalg.inv(V)
    B = np.array(
        [
            [0.0, -0.05, 0.05],
            [-0.1, -0.3, -0.002],
            [-2.0, 0.5, 0.01],
            [0.02, 0.0, 0.0],
            [0.0, 0.1, 0.0],
        ]
    )
    return A, B


def _random_stable(seed: int = 11) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((5, 5))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.3) * np.eye(5)
    return A, rng.standard_normal((5, 3))


def _simulate(
    A: np.ndarray,
    B: np.ndarray,
    E: np.ndarray,
    K: np.ndarray | None = None,
    c: np.ndarray | None = None,
    x0: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH simulation: expm of [[A, B, c], 0] dt; u_k = e_k - K x_k held over frame k."""
    n, m = B.shape
    M = np.zeros((n + m + 1, n + m + 1))
    M[:n, :n], M[:n, n : n + m] = A, B
    if c is not None:
        M[:n, -1] = c
    Ed = sla.expm(M * DT)
    Phi, Gamma, cd = Ed[:n, :n], Ed[:n, n : n + m], Ed[:n, -1]
    X, U = np.zeros((E.shape[0], n)), E.copy()
    x = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float)
    for k in range(E.shape[0]):
        X[k] = x
        if K is not None:
            U[k] = E[k] - K @ x
        x = Phi @ x + Gamma @ U[k] + cd
    return X, U


@pytest.fixture(scope="module")
def excitation() -> np.ndarray:
    return generate(MultisineSpec(amplitude=(1.0, 2.0, 4.0)), N, DT)


@pytest.mark.parametrize("system", [_approach, _random_stable])
def test_exact_recovery_open_loop(system, excitation: np.ndarray) -> None:
    A, B = system()
    X, U = _simulate(A, B, excitation)
    model = identify(X, U, DT)
    assert _rel(model.A, A) < 1e-6 and _rel(model.B, B) < 1e-6
    assert np.max(np.abs(model.c)) < 1e-8
    assert model.rank == model.n_params == 9 and model.condition_number < 1e3
    assert min(model.r2) > 1.0 - 1e-12 and max(model.normalized_residual) < 1e-8
    assert model.state_names == ("dv", "dalpha", "dq", "dtheta", "dh")
    assert model.units["dq"] == "deg/s" and model.units["dp"] == "%"


def test_exact_recovery_closed_loop(excitation: np.ndarray) -> None:
    A, B = _approach()
    K = B.T @ sla.solve_continuous_are(A, B, 10.0 * np.eye(5), np.eye(3))
    X, U = _simulate(A, B, 0.5 * excitation, K=K, x0=[0.7, -1.0, 0.8, 1.2, 1.3])
    model = identify(X, U, DT)
    assert _rel(model.A, A) < 1e-6 and _rel(model.B, B) < 1e-6


def test_integral_method_is_close_and_no_affine_is_exact(excitation: np.ndarray) -> None:
    A, B = _approach()
    X, U = _simulate(A, B, excitation)
    approx = identify(X, U, DT, FitSettings(method="integral"))
    assert approx.method == "integral"
    assert _rel(approx.A, A) < 1e-3 and _rel(approx.B, B) < 1e-3
    plain = identify(X, U, DT, FitSettings(affine=False))
    assert plain.n_params == 8 and not plain.affine
    assert _rel(plain.A, A) < 1e-6 and _rel(plain.B, B) < 1e-6


def test_affine_term_recovers_constant_offsets(excitation: np.ndarray) -> None:
    A, B = _approach()
    c0 = np.array([0.1, -0.2, 0.05, 0.0, 0.3])
    X, U = _simulate(A, B, excitation, c=c0)
    model = identify(X, U, DT)
    np.testing.assert_allclose(model.c, c0, atol=1e-8)
    assert _rel(model.A, A) < 1e-6
    # A trim offset in the logged states: x_log = x + x_trim gives c = -A x_trim.
    X0, U0 = _simulate(A, B, excitation)
    x_trim = np.array([70.0, 8.0, 0.0, 4.5, 300.0])
    shifted = identify(X0 + x_trim, U0 + np.array([-3.0, 0.0, 75.0]), DT)
    assert _rel(shifted.A, A) < 1e-6 and _rel(shifted.B, B) < 1e-6
    c_expected = -A @ x_trim - B @ np.array([-3.0, 0.0, 75.0])
    np.testing.assert_allclose(shifted.c, c_expected, rtol=1e-6, atol=1e-8)


def test_unexcited_input_is_named_with_rank(excitation: np.ndarray) -> None:
    A, B = _approach()
    E = excitation.copy()
    E[:, 1] = 0.0
    X, U = _simulate(A, B, E)
    with pytest.raises(AftcError) as err:
        identify(X, U, DT)
    msg = str(err.value)
    assert "input 'dc'" in msg and "rank 8 (needed 9)" in msg
    assert "input 'de'" not in msg and "\n" not in msg


def test_collinear_inputs_and_pure_feedback_are_refused(excitation: np.ndarray) -> None:
    A, B = _approach()
    E = excitation.copy()
    E[:, 1] = 2.0 * E[:, 0]
    X, U = _simulate(A, B, E)
    with pytest.raises(AftcError, match=r"input 'de'.*input 'dc'|input 'dc'.*input 'de'"):
        identify(X, U, DT)
    K = B.T @ sla.solve_continuous_are(A, B, np.eye(5), np.eye(3))
    X, U = _simulate(A, B, 0.0 * excitation, K=K, x0=np.ones(5))
    with pytest.raises(AftcError, match=r"rank [0-7] \(needed 9\)"):
        identify(X, U, DT)


def test_too_short_record_is_refused(excitation: np.ndarray) -> None:
    A, B = _approach()
    X, U = _simulate(A, B, excitation[:60])
    with pytest.raises(AftcError, match=r"record too short: 59 transitions.*rank \d+ \(needed 9\)"):
        identify(X, U, DT)
    with pytest.raises(AftcError, match=r"rank 5 \(needed 9\)"):
        identify(X[:6], U[:6], DT, FitSettings(samples_per_parameter=0))


def test_bad_streams_are_refused(excitation: np.ndarray) -> None:
    A, B = _approach()
    X, U = _simulate(A, B, excitation)
    Xn = X.copy()
    Xn[123, 2] = np.nan
    with pytest.raises(AftcError, match="X has NaN/inf at row 123"):
        identify(Xn, U, DT)
    Un = U.copy()
    Un[4000, 0] = np.inf
    with pytest.raises(AftcError, match="U has NaN/inf at row 4000"):
        identify(X, Un, DT)
    with pytest.raises(AftcError, match="rows"):
        identify(X, U[:-1], DT)
    with pytest.raises(AftcError, match=r"U must be \(N, m\)"):
        identify(X, U[:, 0], DT)
    with pytest.raises(AftcError, match="state_names"):
        identify(X, U, DT, channels=Channels(state_names=["a", "b"]))
    with pytest.raises(AftcError, match="method"):
        identify(X, U, DT, FitSettings(method="subspace"))
    with pytest.raises(AftcError, match="dt"):
        identify(X, U, -DT)


def test_generic_sizes_and_names(excitation: np.ndarray) -> None:
    A, B = _random_stable(3)
    B = B[:, :2]
    X, U = _simulate(A, B, excitation[:, [0, 2]])
    model = identify(X, U, DT, channels=Channels(input_names=["de", "dp"], units={"dv": "kt"}))
    assert model.input_names == ("de", "dp") and model.units["dv"] == "kt"
    assert _rel(model.B, B) < 1e-6
    A3, B3 = A[:3, :3] - np.eye(3), B[:3]
    X3, U3 = _simulate(A3, B3, excitation[:, [0, 2]])
    small = identify(X3, U3, DT)
    assert small.state_names == ("x0", "x1", "x2") and small.input_names == ("u0", "u1")
    assert _rel(small.A, A3) < 1e-6


def test_model_round_trips_through_json(excitation: np.ndarray) -> None:
    A, B = _approach()
    X, U = _simulate(A, B, excitation)
    model = identify(X, U, DT)
    back = IdentifiedModel.from_dict(json.loads(json.dumps(model.to_dict())))
    assert np.array_equal(back.A, model.A) and np.array_equal(back.B, model.B)
    assert back.eigenvalues == model.eigenvalues and back.r2 == model.r2
    assert back.to_dict() == model.to_dict()
    with pytest.raises(AftcError, match="missing"):
        IdentifiedModel.from_dict({"A": [[0.0]]})
    Phi, Gamma, cd = model.discrete()
    Phi_ref, Gamma_ref, _ = zoh_discretize(A, B, DT)
    np.testing.assert_allclose(Phi, Phi_ref, atol=1e-12)
    np.testing.assert_allclose(Gamma, Gamma_ref, atol=1e-12)
