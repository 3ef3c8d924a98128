"""Structured identification: kinematic rows imposed exactly, dynamic rows fitted (ZOH)."""

from __future__ import annotations

import numpy as np
import pytest

from aftc_jsb.learning.synthetic import multisine, zoh_simulate
from aftc_jsb.plant.coords import paper_coordinates
from aftc_jsb.plant.linearize import jacobian
from aftc_jsb.sysid.identify import identify
from aftc_jsb.sysid.structured import identify_structured, kinematic_rows

DT = 1.0 / 120.0


@pytest.fixture(scope="module")
def cvf_jacobian(cvf_trim):
    return jacobian(cvf_trim)


def test_kinematic_rows_match_the_jacobian(cvf_trim, cvf_jacobian) -> None:
    rows = kinematic_rows(paper_coordinates(cvf_trim).vt0_mps, cvf_trim.gamma_deg)
    for i, (a_row, b_row) in rows.items():
        assert np.allclose(a_row, cvf_jacobian.a[i], rtol=1e-3, atol=1e-5), i
        assert np.allclose(b_row, cvf_jacobian.b[i], atol=1e-6), i
    assert rows[4][0][1] < 0.0 < rows[4][0][3]  # dh' = V/cos(gamma0) (dtheta - dalpha)


def _episodes(A: np.ndarray, B: np.ndarray, count: int = 4, frames: int = 1500):
    Xs, Us = [], []
    for i in range(count):
        E = multisine(frames, B.shape[1], DT, seed=10 + i, wmin=0.05, amp=0.5)
        x0 = np.random.default_rng(i).normal(size=A.shape[0])
        s = zoh_simulate(A, B, DT, E, x0=x0)
        Xs.append(s.X)
        Us.append(s.U)
    return np.vstack(Xs), np.vstack(Us), np.repeat(np.arange(count), frames)


def test_multi_episode_exact_zoh_gives_a_and_b_to_1e_10(cvf_trim, cvf_jacobian) -> None:
    A, B = cvf_jacobian.a.copy(), cvf_jacobian.b.copy()
    rows = kinematic_rows(paper_coordinates(cvf_trim).vt0_mps, cvf_trim.gamma_deg)
    for i, (a_row, b_row) in rows.items():
        A[i], B[i] = a_row, b_row
    X, U, ep = _episodes(A, B)
    fit = identify_structured(X, U, DT, rows, episodes=ep)
    assert np.abs(fit.model.A - A).max() < 1e-10 and np.abs(fit.model.B - B).max() < 1e-10
    for i, (a_row, b_row) in rows.items():  # imposed rows are exact, not fitted
        assert np.array_equal(fit.model.A[i], a_row) and np.array_equal(fit.model.B[i], b_row)
        assert fit.model.c[i] == 0.0 and not fit.std[i].any()
    report = fit.report()
    assert report["imposed_rows"] == ["dtheta", "dh"]
    assert set(report["input_energy"]) == {"de", "dc", "dp"}
    assert len(report["eigenvalues_95ci"]) == 5


def test_imposed_rows_stay_exact_on_noisy_data_and_intervals_cover(cvf_trim, cvf_jacobian) -> None:
    A, B = cvf_jacobian.a.copy(), cvf_jacobian.b.copy()
    rows = kinematic_rows(paper_coordinates(cvf_trim).vt0_mps, cvf_trim.gamma_deg)
    for i, (a_row, b_row) in rows.items():
        A[i], B[i] = a_row, b_row
    X, U, ep = _episodes(A, B)
    rng = np.random.default_rng(0)
    Xn = X + 1e-4 * rng.normal(size=X.shape) * np.array([1, 1, 1, 0, 0])
    fit = identify_structured(Xn, U, DT, rows, episodes=ep)
    free = identify(Xn, U, DT, episodes=ep)
    assert abs(free.B[3, 0]) > 0.0 and fit.model.B[3, 0] == 0.0
    assert np.array_equal(fit.model.A[3], rows[3][0])
    ci = fit.intervals()
    assert "A[dv,dalpha]" in ci and "A[dtheta,dq]" not in ci
    assert all(half > 0.0 for _, half in ci.values())
