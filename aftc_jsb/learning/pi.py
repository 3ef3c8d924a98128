"""Off-policy policy iteration for P_t of (19)/(21) and K_t (20): Jiang & Jiang, Automatica 48(10).

Needs a stabilising K_0 and refuses (AftcError) when the data show it is not: the regressor
loses rank, P_k is not positive definite, or P_k does not decrease monotonically (Kleinman).
"""

from __future__ import annotations

import numpy as np

from aftc_jsb.errors import AftcError
from aftc_jsb.learning.data import LearningData
from aftc_jsb.learning.result import SolverOutput
from aftc_jsb.learning.settings import LearnSettings
from aftc_jsb.learning.svec import n_sym, phi, svec, unsvec


def _regressor(
    data: LearningData, K: np.ndarray, R: np.ndarray, Q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Jiang & Jiang (2012) rows: [dxx, -2 (Ixu + Ixx K^T) R, -2 Ix, -2 Iw] theta = -<Ixx, Q_k>."""
    N, n, m = data.n_intervals, data.n, data.m
    Z = data.ixu + data.ixx @ K.T  # (N, n, m)
    blocks = [data.dxx, -2.0 * np.swapaxes(Z @ R, 1, 2).reshape(N, m * n)]
    if data.ix is not None:
        blocks.append(-2.0 * data.ix)
    if data.iw is not None:
        blocks.append(-2.0 * np.swapaxes(data.iw, 1, 2).reshape(N, m * n))
    Qk = Q + K.T @ R @ K
    return np.hstack(blocks), -(phi(data.ixx) @ svec(Qk))


def _evaluate(
    data: LearningData, K: np.ndarray, R: np.ndarray, Q: np.ndarray, k: int
) -> tuple[np.ndarray, float]:
    """One policy evaluation and improvement from data: theta = [svec P_k-1 | K_k | ...]."""
    Theta, b = _regressor(data, K, R, Q)
    scale = np.linalg.norm(Theta, axis=0)
    scale[scale == 0] = 1.0
    sol, _, rank, _ = np.linalg.lstsq(Theta / scale, b, rcond=data.rank_rtol)
    if rank < Theta.shape[1]:
        raise AftcError(
            f"policy iteration step {k}: regressor rank {rank} < {Theta.shape[1]} although "
            f"the data are exciting (rank {data.rank}): A - B K_{k - 1} has eigenvalues "
            "summing to zero, so K_0 is not stabilising; use method='vi'"
        )
    theta = sol / scale
    return theta, float(np.linalg.norm(Theta @ theta - b) / max(float(np.linalg.norm(b)), 1e-300))


def _check_step(P: np.ndarray, P_prev: np.ndarray | None, res: float, k: int, mono: float) -> None:
    """Refuse a P_k that is not positive definite or grew beyond ``mono`` |P_k| (Kleinman)."""
    lam = np.linalg.eigvalsh(P)
    if lam[0] <= 1e-9 * abs(lam[-1]):
        raise AftcError(
            f"policy iteration step {k}: P_{k - 1} is not positive definite (eigenvalues "
            f"{lam[0]:.3g} .. {lam[-1]:.3g}): K_{k - 1} does not stabilise the plant "
            "(K_0 not stabilising); use method='vi'"
        )
    if P_prev is None:
        return
    worst = float(np.linalg.eigvalsh(P_prev - P)[0])
    allowed = max(mono, 10.0 * res) * float(np.linalg.norm(P))
    if worst < -allowed:
        raise AftcError(
            f"policy iteration step {k}: P_k grew (P_k-1 - P_k has eigenvalue "
            f"{worst:.3g} < -{allowed:.3g}): iteration not monotone, K_0 not "
            "stabilising or data inconsistent; use method='vi'"
        )


def policy_iteration(
    data: LearningData, Q: np.ndarray, R: np.ndarray, K0: np.ndarray, settings: LearnSettings
) -> SolverOutput:
    """P_t of (19)/(21) and K_t (20) by off-policy PI from the stabilising K0 (m x n)."""
    n, m, s = data.n, data.m, n_sym(data.n)
    tol = settings.tol("pi")
    K, P, P_prev = K0.copy(), np.zeros((n, n)), None
    theta = np.zeros(0)
    hist: list[float] = []
    res: list[float] = []
    converged, k = False, 0
    for k in range(1, settings.max_iter("pi") + 1):
        theta, r = _evaluate(data, K, R, Q, k)
        res.append(r)
        P = unsvec(theta[:s], n)
        _check_step(P, P_prev, r, k, settings.mono_rtol)
        if P_prev is not None:
            hist.append(float(np.linalg.norm(P - P_prev)))
            converged = hist[-1] <= tol * float(np.linalg.norm(P))
        K = theta[s : s + m * n].reshape(m, n)
        if converged:
            break
        P_prev = P
    mn = m * n
    return SolverOutput(
        method="pi",
        P=P,
        K=K,
        pd=theta[s + mn : s + mn + n] if data.ix is not None else None,
        iterations=k,
        converged=converged,
        history=hist,
        residuals=res,
    )
