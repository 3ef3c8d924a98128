"""Control laws (aftc_jsb.loop.law) against independent computations (numpy, solve_ivp, expm)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.linalg import expm, solve_continuous_are

from aftc_jsb.errors import AftcError
from aftc_jsb.loop.adaptive import AdaptiveLaw
from aftc_jsb.loop.law import (
    ConstantGamma,
    ControlLaw,
    ExpGamma,
    LawState,
    LqrLaw,
    NoControl,
    gamma_from_spec,
)

DT = 1.0 / 120.0
X0 = np.array([0.7, -1.0, 0.8, 1.2, 1.3])
PAPER = {"eps": 1.0, "k4_hat0": 1.45, "k5_hat0": 0.9, "gamma": 0.02, "r4": 20.0, "r5": 20.0}

# An approach-aircraft-like plant, x = [dv m/s, dalpha deg, dq deg/s, dtheta deg, dh m],
# u = [elevator deg, direct-lift surface deg, throttle %]; derivatives fitted to a
# short period of 1.40 rad/s, zeta 0.45, a phugoid of 0.18 rad/s, zeta 0.15 and a
# height mode at -0.0022 1/s.
_D = math.pi / 180.0
A = np.array(
    [
        [-0.0721, 0.0665, 0.0, -9.81 * _D, -0.0003],
        [-0.2341, -0.6683, 1.0, 0.0, 0.0],
        [0.006, -1.5732, -0.5757, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0, 0.0],
        [0.0, -72.0 * _D, 0.0, 72.0 * _D, 0.0],
    ]
)
B = np.array(
    [
        [0.0, -0.05, 0.03],
        [-0.02, -0.35, 0.0],
        [-0.4, -0.25, 0.002],
        [0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0],
    ]
)
B_STRONG = B.copy()
B_STRONG[2, 0] = -0.8  # twice the elevator power: K_t B's largest eigenvalue 2.8


def lqr(A: np.ndarray, B: np.ndarray, R: np.ndarray, q: float = 10.0) -> np.ndarray:
    """K_t = R^-1 B^T P_t (20) from the Riccati equation (19)."""
    P = solve_continuous_are(A, B, q * np.eye(A.shape[0]), R)
    return np.linalg.solve(R, B.T @ P)


def zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = expm(M * dt)
    return E[:n, :n], E[:n, n:]


def closed_loop(
    law: ControlLaw,
    A: np.ndarray,
    B: np.ndarray,
    T: float,
    hz: float = 120.0,
    rho: np.ndarray | None = None,
    G: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """x' = A x + B rho u + B G, exact ZOH per frame; compute, then advance, then step."""
    dt = 1.0 / hz
    Phi, Gam = zoh(A, B, dt)
    rho = np.eye(B.shape[1]) if rho is None else rho
    G = np.zeros(B.shape[1]) if G is None else G
    N = round(T * hz)
    X, U = np.empty((N + 1, A.shape[0])), np.empty((N, B.shape[1]))
    K45 = np.full((N + 1, 2), np.nan)
    X[0], K45[0] = X0, (law.k4_hat, law.k5_hat)
    u = np.zeros(B.shape[1])
    for k in range(N):
        t = k / hz
        law.compute(t, X[k], u)
        law.advance(t, X[k], dt)
        U[k] = u
        X[k + 1] = Phi @ X[k] + Gam @ (rho @ u + G)
        K45[k + 1] = (law.k4_hat, law.k5_hat)
        if law.diverged:
            return {"X": X[: k + 2], "U": U[: k + 1], "K45": K45[: k + 2]}
    return {"X": X, "U": U, "K45": K45}


def paper_law(K_t: np.ndarray, **kw: object) -> AdaptiveLaw:
    args = {**PAPER, **kw}
    return AdaptiveLaw(K_t, np.eye(K_t.shape[0]), **args)  # type: ignore[arg-type]


def test_plant_has_the_approach_modes() -> None:
    ev = np.linalg.eigvals(A)
    wn, zeta = np.abs(ev), -ev.real / np.abs(ev)
    assert np.any(np.isclose(wn, 1.40, atol=0.01) & np.isclose(zeta, 0.45, atol=0.01))
    assert np.any(np.isclose(wn, 0.18, atol=0.01) & np.isclose(zeta, 0.15, atol=0.01))
    assert np.min(wn) < 0.01


# --------------------------------------------------------------------------- the terms


def test_terms_match_hand_computed_formulas_and_write_into_out() -> None:
    rng = np.random.default_rng(1)
    K = rng.normal(size=(3, 5))
    L = rng.normal(size=(3, 3))
    R = L @ L.T + 0.5 * np.eye(3)
    law = AdaptiveLaw(K, R, eps=0.7, k4_hat0=1.45, k5_hat0=0.9, gamma=0.02, r4=20, r5=20)
    out = np.zeros(3)
    views = (law.K1, law.K2, law.K3)
    for _ in range(5):
        x = rng.normal(size=5)
        k4, k5 = law.k4_hat, law.k5_hat
        ret = law.compute(0.3, x, out)
        assert ret is out
        rkx = R @ (K @ x)
        s = np.linalg.norm(rkx)
        K1 = -0.7 * (K @ x)  # (26)
        K2 = -(k4**2 / (k4 * s + 0.02)) * rkx  # (27), docs/errata.md item 1: k4_hat**2
        K3 = -0.5 * k5 * rkx  # (28)
        np.testing.assert_allclose(law.K1, K1, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(law.K2, K2, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(law.K3, K3, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(out, K1 + K2 + K3, rtol=1e-12, atol=1e-13)  # (23)
        assert law.norm_RKx == pytest.approx(s, rel=1e-13)
        # the diagnostics are the same read-only views every frame (no new arrays)
        assert all(a is b for a, b in zip(views, (law.K1, law.K2, law.K3), strict=True))
        law.advance(0.3, x, DT)
    with pytest.raises(ValueError):
        law.K1[0] = 1.0


def test_k4_hat_zero_gives_no_k2_and_lqr_nocontrol_write_into_out() -> None:
    K = np.arange(15.0).reshape(3, 5) / 10
    law = AdaptiveLaw(K, np.eye(3), eps=1, k4_hat0=0, k5_hat0=0, gamma=0.02, r4=1, r5=1)
    x, out = np.ones(5), np.full(3, np.nan)
    assert law.compute(0.0, x, out) is out
    np.testing.assert_array_equal(law.K2, 0.0)
    np.testing.assert_allclose(out, -K @ x, rtol=1e-14)
    lq = LqrLaw(K)
    assert lq.compute(0.0, x, out) is out
    np.testing.assert_allclose(out, -K @ x, rtol=1e-14)
    assert math.isnan(lq.k4_hat) and math.isnan(lq.k5_hat)
    nc = NoControl(3, 5)
    assert nc.compute(0.0, x, out) is out
    np.testing.assert_array_equal(out, 0.0)
    nc.advance(0.0, x, DT)
    assert not nc.diverged and nc.reason == ""


def test_wrong_shapes_at_compute_raise_aftc_error() -> None:
    law = paper_law(np.ones((3, 5)))
    with pytest.raises(AftcError, match="out"):
        law.compute(0.0, np.ones(5), np.zeros(2))
    with pytest.raises(AftcError, match="x must be"):
        law.compute(0.0, np.ones(4), np.zeros(3))
    with pytest.raises(AftcError, match="t must be"):
        law.compute(math.nan, np.ones(5), np.zeros(3))
    with pytest.raises(AftcError, match="dt"):
        law.advance(0.0, np.ones(5), 0.0)


# --------------------------------------------------------------------------- adaptation


def _ivp_frame(k0: tuple[float, float], s: float, g: float, r4: float, r5: float, dt: float):
    """(30)-(31) with s = ||R K_t x|| and gamma held over the frame, by solve_ivp."""

    def rhs(_t: float, k: np.ndarray) -> list[float]:
        return [-r4 * g * k[0] + 2 * r4 * s, -r5 * g * k[1] + r5 * s**2]

    sol = solve_ivp(rhs, (0.0, dt), list(k0), method="DOP853", rtol=1e-13, atol=1e-14)
    return sol.y[:, -1]


@pytest.mark.parametrize(
    ("gamma", "r4", "r5", "scale"),
    [
        (0.02, 20.0, 20.0, 1.0),
        (0.5, 3.0, 7.0, 4.0),
        (1e-13, 20.0, 20.0, 1.0),
        (0.02, 1e-3, 2.0, 0.1),
    ],
)
def test_exact_update_matches_solve_ivp_over_one_frame(
    gamma: float, r4: float, r5: float, scale: float
) -> None:
    K = np.array([[1.0, 0.5, -0.2], [0.0, 2.0, 1.0]])
    R = np.array([[2.0, 0.3], [0.3, 1.0]])
    law = AdaptiveLaw(K, R, eps=1, k4_hat0=1.45, k5_hat0=0.9, gamma=gamma, r4=r4, r5=r5)
    x = scale * np.array([0.7, -1.0, 0.8])
    s = float(np.linalg.norm(R @ K @ x))
    law.advance(2.0, x, DT)
    ref = _ivp_frame((1.45, 0.9), s, gamma, r4, r5, DT)
    assert abs(law.k4_hat - ref[0]) < 1e-10
    assert abs(law.k5_hat - ref[1]) < 1e-10
    assert law.snapshot() == LawState(2.0 + DT, law.k4_hat, law.k5_hat)


def test_exact_update_matches_piecewise_constant_ode_over_many_frames() -> None:
    K = lqr(A, B, np.eye(3))
    gamma = ExpGamma(0.05, 0.3)  # varies from frame to frame, held within each
    law = AdaptiveLaw(K, np.eye(3), eps=1, k4_hat0=1.45, k5_hat0=0.9, gamma=gamma, r4=5, r5=3)
    k_ref = np.array([1.45, 0.9])
    rng = np.random.default_rng(7)
    for k in range(240):
        t = k * DT
        x = X0 * math.exp(-0.5 * t) * math.cos(3 * t) + 0.05 * rng.normal(size=5)
        s = float(np.linalg.norm(K @ x))
        law.advance(t, x, DT)
        k_ref = _ivp_frame((k_ref[0], k_ref[1]), s, gamma(t), 5.0, 3.0, DT)
        assert abs(law.k4_hat - k_ref[0]) <= 1e-10 * max(1.0, abs(k_ref[0]))
        assert abs(law.k5_hat - k_ref[1]) <= 1e-10 * max(1.0, abs(k_ref[1]))


# --------------------------------------------------------------------------- closed loop


def test_adaptive_law_stabilises_the_fault_free_plant_at_120_hz() -> None:
    K = lqr(A, B, np.eye(3))
    law = paper_law(K)
    run = closed_loop(law, A, B, T=30.0)
    X, K45 = run["X"], run["K45"]
    assert not law.diverged, law.reason
    assert len(X) == 3601
    assert np.linalg.norm(X[-1]) < 1e-2 * np.linalg.norm(X0)
    assert np.all(np.isfinite(run["U"]))
    # bounded estimates (Figure 1): they rise with ||R K_t x|| and decay with it
    assert np.all(np.isfinite(K45)) and np.all(K45 >= 0)
    assert K45.max(axis=0)[0] < 100 and K45.max(axis=0)[1] < 1000
    assert K45[-1, 0] < K45.max(axis=0)[0] and K45[-1, 1] < K45.max(axis=0)[1]


def test_adaptive_law_bounded_with_loss_of_effectiveness_and_constant_disturbance() -> None:
    K = lqr(A, B, np.eye(3))
    law = paper_law(K)
    run = closed_loop(law, A, B, T=30.0, rho=np.diag([0.5, 1.0, 1.0]), G=np.array([-1, 0, 0.0]))
    assert not law.diverged, law.reason
    assert np.all(np.isfinite(run["X"])) and np.linalg.norm(run["X"][-1]) < 10


def test_lqr_law_matches_the_exact_sampled_closed_loop() -> None:
    K = lqr(A, B, np.eye(3))
    run = closed_loop(LqrLaw(K), A, B, T=30.0)
    Phi, Gam = zoh(A, B, DT)
    Acl = Phi - Gam @ K
    for k in (1, 10, 120, 1200, 3600):
        ref = np.linalg.matrix_power(Acl, k) @ X0
        np.testing.assert_allclose(run["X"][k], ref, rtol=1e-9, atol=1e-12)


def test_sampling_limit_stronger_actuator_diverges_at_120_hz_not_at_1200_hz() -> None:
    """Paper gains r4 = r5 = 20 push k4_hat, k5_hat to ~15 and ~100 within a second,
    so u ~ (1 + k4_hat + k5_hat / 2) K_t x: a ZOH loop is then unstable once that
    factor times the largest eigenvalue of K_t B approaches 2 / dt. Measured here:
    the continuous-time loop (1200 Hz) converges, the 120 Hz loop runs away and
    the guard stops it with a reason instead of raising."""
    K = lqr(A, B_STRONG, np.eye(3))
    assert max(np.linalg.eigvals(K @ B_STRONG).real) > 2.5
    fast = paper_law(K)
    run = closed_loop(fast, A, B_STRONG, T=30.0, hz=1200.0)
    assert not fast.diverged
    assert np.linalg.norm(run["X"][-1]) < 1e-2 * np.linalg.norm(X0)
    slow = paper_law(K)
    run = closed_loop(slow, A, B_STRONG, T=30.0)
    assert slow.diverged
    assert slow.reason.startswith(("adaptive estimates diverged (k", "non-finite control"))
    assert np.all(np.isfinite(run["U"]))


# --------------------------------------------------------------------------- R schedule


@pytest.mark.parametrize("relearn", [False, True])
def test_r_switch_at_15_s_changes_the_gain_at_the_first_frame_with_t_ge_15(relearn: bool) -> None:
    R1, R2 = np.eye(3), 0.01 * np.eye(3)
    K1 = lqr(A, B, R1)
    K2 = lqr(A, B, R2) if relearn else K1
    law = paper_law(K1, R_schedule=[(15.0, R2, K2 if relearn else None)])
    u, k_before = np.zeros(3), None
    for k in range(1790, 1811):
        t = k / 120.0
        x = X0 * math.exp(-0.05 * t) * (1 + 0.1 * math.sin(t))
        k4, k5 = law.k4_hat, law.k5_hat
        law.compute(t, x, u)
        assert (law.k4_hat, law.k5_hat) == (k4, k5)  # compute never moves the estimates
        R, K = (R2, K2) if t >= 15.0 else (R1, K1)
        assert law.active_segment == (1 if k >= 1800 else 0)
        np.testing.assert_array_equal(law.K_t, K)
        rkx = R @ K @ x
        s = np.linalg.norm(rkx)
        expected = -(K @ x) - (k4**2 / (k4 * s + 0.02)) * rkx - 0.5 * k5 * rkx
        np.testing.assert_allclose(u, expected, rtol=1e-12, atol=1e-14)
        law.advance(t, x, DT)
        # the exact step (30)-(31) of this frame, with this frame's segment: no jump
        e = math.exp(-20 * 0.02 * DT)
        assert law.k4_hat == pytest.approx(k4 * e + 2 * s / 0.02 * (1 - e), rel=1e-12)
        assert law.k5_hat == pytest.approx(k5 * e + s**2 / 0.02 * (1 - e), rel=1e-12)
        if k == 1799:
            k_before = (law.k4_hat, law.k5_hat)
        if k == 1800:
            assert k_before is not None
            assert abs(k4 - k_before[0]) == 0 and abs(k5 - k_before[1]) == 0
    # kept: R K_t x shrinks 100x, K1 = -eps K_t x unchanged; re-learned: K_t itself grows
    assert (np.abs(law.K_t).max() > 5 * np.abs(K1).max()) == relearn
    law.reset()
    assert law.active_segment == 0 and law.k4_hat == 1.45
    law.compute(15.0, X0, u)
    law.compute(1.0, X0, u)  # going back in time finds the earlier segment
    assert law.active_segment == 0


def test_schedule_is_validated() -> None:
    K = np.ones((3, 5))
    with pytest.raises(AftcError, match=r"R_schedule\[1\] t_switch"):
        paper_law(K, R_schedule=[(15.0, np.eye(3), None), (10.0, np.eye(3), None)])
    with pytest.raises(AftcError, match=r"R_schedule\[0\] R must be positive definite"):
        paper_law(K, R_schedule=[(15.0, -np.eye(3), None)])
    with pytest.raises(AftcError, match=r"R_schedule\[0\] K_t must be 3x5"):
        paper_law(K, R_schedule=[(15.0, np.eye(3), np.ones((3, 4)))])
    with pytest.raises(AftcError, match=r"R_schedule\[0\] must be"):
        paper_law(K, R_schedule=[(15.0, np.eye(3))])


# --------------------------------------------------------------------------- divergence


def test_divergence_guard_sets_the_flag_before_the_next_compute() -> None:
    K = lqr(A, B, np.eye(3))
    law = paper_law(K, r5=1e6)
    x, u = 1e4 * X0, np.zeros(3)
    law.compute(12.3, x, u)
    assert not law.diverged and np.all(np.isfinite(u))
    law.advance(12.3, x, DT)  # k5_hat -> about ||R K_t x||**2 / gamma > 1e9
    assert law.diverged
    assert law.reason.startswith("adaptive estimates diverged (k5_hat = ")
    assert law.reason.endswith("exceeded the bound 1e+09)")  # the runner appends the time
    assert law.snapshot().t == pytest.approx(12.3 + DT)
    frozen = law.snapshot()
    assert frozen.k5_hat > 1e9 and math.isfinite(frozen.k5_hat)
    law.advance(12.3 + DT, x, DT)
    assert law.snapshot() == frozen  # estimates frozen once diverged
    assert np.all(np.isfinite(law.compute(12.3 + DT, x, u)))
    law.reset()
    assert not law.diverged and law.reason == "" and law.k5_hat == 0.9


@pytest.mark.filterwarnings("ignore:overflow encountered")
def test_non_finite_update_is_not_applied_and_non_finite_u_is_zeroed() -> None:
    K = lqr(A, B, np.eye(3))
    law = paper_law(K)
    law.advance(0.0, 1e160 * X0, DT)  # ||R K_t x||**2 overflows
    assert law.diverged
    assert law.reason == "adaptive estimates diverged (k4_hat became inf; k5_hat became inf)"
    assert math.isfinite(law.k5_hat) and math.isfinite(law.k4_hat)
    lq, u = LqrLaw(K), np.zeros(3)
    x = X0.copy()
    x[1] = math.nan
    assert np.all(lq.compute(0.0, x, u) == 0.0)
    assert lq.diverged and lq.reason.startswith("non-finite control")
    ad = paper_law(K)
    assert np.all(ad.compute(0.0, x, u) == 0.0) and ad.diverged


# --------------------------------------------------------------------------- gamma(t)


def test_gamma_from_spec() -> None:
    assert gamma_from_spec(0.02)(5.0) == 0.02
    assert isinstance(gamma_from_spec({"kind": "constant", "value": 0.02}), ConstantGamma)
    g = gamma_from_spec({"kind": "exp", "value": 0.5, "rate": 0.1})
    assert g(10.0) == pytest.approx(0.5 * math.exp(-1.0), rel=1e-15)

    def fn(t: float) -> float:
        return 0.01 + 0.01 * math.exp(-t)

    assert gamma_from_spec(fn) is fn
    for bad, what in [
        (-0.1, "gamma value"),
        (math.nan, "gamma value"),
        ({"kind": "expression", "text": "0.02"}, "gamma kind"),
        ({"kind": "exp", "value": 0.5}, "needs keys"),
        ({"kind": "exp", "value": 0.5, "rate": -1.0}, "gamma rate"),
        ("0.02", "gamma must be"),
        (True, "gamma must be"),
    ]:
        with pytest.raises(AftcError, match=what):
            gamma_from_spec(bad)  # type: ignore[arg-type]


@pytest.mark.parametrize("value", [0.0, -0.01, math.nan, math.inf])
def test_gamma_not_positive_finite_when_evaluated_raises(value: float) -> None:
    law = paper_law(np.ones((3, 5)), gamma=lambda t: value)
    with pytest.raises(AftcError, match="gamma"):
        law.compute(1.0, X0, np.zeros(3))
    with pytest.raises(AftcError, match="gamma"):
        law.advance(1.0, X0, DT)


# --------------------------------------------------------------------------- summaries


def test_to_dict_is_json_ready_and_snapshot() -> None:
    K = lqr(A, B, np.eye(3))
    law = paper_law(K, R_schedule=[(15.0, 0.01 * np.eye(3), None)])
    d = json.loads(json.dumps(law.to_dict()))
    assert d["law"] == "adaptive" and d["gamma"] == {"kind": "constant", "value": 0.02}
    assert d["R_schedule"][0]["t_switch"] == 15.0
    np.testing.assert_allclose(d["R_schedule"][0]["K_t"], K)  # kept
    assert (d["eps"], d["k4_hat0"], d["k5_hat0"], d["r4"], d["r5"]) == (1, 1.45, 0.9, 20, 20)
    json.dumps(LqrLaw(K).to_dict())
    json.dumps(NoControl(3).to_dict())
    assert law.snapshot().to_dict() == {"t": 0.0, "k4_hat": 1.45, "k5_hat": 0.9}
    assert isinstance(law, ControlLaw)


# --------------------------------------------------------------------------- bad input

_GOOD = {
    "K_t": np.ones((3, 5)),
    "R": np.eye(3),
    "eps": 1.0,
    "k4_hat0": 1.45,
    "k5_hat0": 0.9,
    "gamma": 0.02,
    "r4": 20.0,
    "r5": 20.0,
}
_SCALARS = ["eps", "k4_hat0", "k5_hat0", "gamma", "r4", "r5"]


@pytest.mark.parametrize(
    ("name", "value", "match"),
    [
        ("K_t", np.ones(5), "K_t"),
        ("K_t", [[1.0, math.nan]], "K_t"),
        ("K_t", "abc", "K_t"),
        ("R", np.eye(2), "R must be 3x3"),
        ("R", np.array([[1.0, 0.5, 0], [0, 1, 0], [0, 0, 1]]), "R must be symmetric"),
        ("R", np.diag([1.0, 0.0, 1.0]), "R must be positive definite"),
        ("eps", 0.0, "eps"),
        ("r4", -1.0, "r4"),
        ("r5", math.inf, "r5"),
        ("k4_hat0", -1e-9, "k4_hat0"),
        ("k5_hat0", math.nan, "k5_hat0"),
        ("k5_hat0", 1e10, "k5_hat0"),
        ("eps", "1", "eps"),
    ],
)
def test_bad_parameters_name_the_parameter(name: str, value: object, match: str) -> None:
    with pytest.raises(AftcError, match=match):
        AdaptiveLaw(**{**_GOOD, name: value})  # type: ignore[arg-type]


_bad_number = st.one_of(
    st.floats(max_value=0.0, exclude_max=False),
    st.just(math.nan),
    st.just(math.inf),
    st.just(-math.inf),
)


@settings(max_examples=150, deadline=None)
@given(name=st.sampled_from(_SCALARS), value=_bad_number)
def test_bad_scalar_raises_aftc_error_naming_it(name: str, value: float) -> None:
    if name in ("k4_hat0", "k5_hat0") and value == 0.0:
        AdaptiveLaw(**{**_GOOD, name: value})  # type: ignore[arg-type]  # zero is allowed
        return
    with pytest.raises(AftcError) as e:
        AdaptiveLaw(**{**_GOOD, name: value})  # type: ignore[arg-type]
    assert name in str(e.value)


@pytest.mark.filterwarnings("ignore:overflow encountered")
@settings(max_examples=150, deadline=None)
@example(vals=dict.fromkeys(_SCALARS, 1.0), k_entry=1.0, r_diag=-9e307)  # once overflowed to NaN
@given(
    vals=st.fixed_dictionaries(
        {k: st.floats(allow_nan=True, allow_infinity=True) for k in _SCALARS}
    ),
    k_entry=st.floats(),
    r_diag=st.floats(),
)
def test_random_parameters_raise_only_aftc_error(
    vals: dict[str, float], k_entry: float, r_diag: float
) -> None:
    # Validity decided here, independently of the law's own checks: eps, gamma, r4, r5
    # finite and > 0; k4_hat0, k5_hat0 finite, >= 0 and within the default bound (1e9);
    # K_t finite; R = diag(r_diag, 1, 1) positive definite, i.e. r_diag finite and > 0.
    def ok(v: float, lo: float, strict: bool, hi: float = math.inf) -> bool:
        return math.isfinite(v) and (v > lo if strict else v >= lo) and v <= hi

    bad = [k for k in ("eps", "gamma", "r4", "r5") if not ok(vals[k], 0.0, True)]
    bad += [k for k in ("k4_hat0", "k5_hat0") if not ok(vals[k], 0.0, False, 1e9)]
    bad += [] if math.isfinite(k_entry) else ["K_t"]
    bad += [] if ok(r_diag, 0.0, True) else ["R"]
    K = np.ones((3, 5))
    K[0, 0] = k_entry
    R = np.diag([r_diag, 1.0, 1.0])
    if bad:
        with pytest.raises(AftcError) as e:
            AdaptiveLaw(K_t=K, R=R, **vals)  # type: ignore[arg-type]
        assert any(name in str(e.value) for name in bad), (bad, str(e.value))
        return
    law = AdaptiveLaw(K_t=K, R=R, **vals)  # type: ignore[arg-type]
    u = law.compute(0.0, X0, np.zeros(3))
    assert u.shape == (3,) and np.all(np.isfinite(u))
