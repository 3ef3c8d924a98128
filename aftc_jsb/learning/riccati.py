"""The LQ problem of (19)-(20): its weights Q, R and the model-based gain K_t = R^-1 B^T P_t."""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg as sla

from aftc_jsb.errors import AftcError
from aftc_jsb.validate import matrix


def _weight(name: str, W: Any, k: int, definite: bool) -> np.ndarray:
    """One weight as a symmetric k x k matrix, PSD (Q) or PD (R); a scalar or vector: diagonal."""
    try:
        W = np.array(W, dtype=float)
    except (TypeError, ValueError) as exc:
        raise AftcError(f"{name} is not a numeric matrix: {exc}") from None
    if W.ndim == 0 or W.ndim == 1 and W.size == k:
        W = np.diag(np.broadcast_to(W, (k,)).astype(float))
    if W.shape != (k, k):
        raise AftcError(f"{name} must be {k}x{k} to match the data, got shape {W.shape}")
    if not np.isfinite(W).all():
        raise AftcError(f"{name} has NaN/inf entries")
    scale = max(float(np.abs(W).max()), 1e-300)
    asym = float(np.abs(W - W.T).max())
    if asym > 1e-10 * scale:
        raise AftcError(f"{name} must be symmetric (max |{name} - {name}^T| = {asym:.3g})")
    W = 0.5 * (W + W.T)
    lam = float(np.linalg.eigvalsh(W).min())
    if not definite and lam < -1e-12 * scale:
        raise AftcError(f"{name} must be positive semidefinite (smallest eigenvalue {lam:.3g})")
    if definite and lam <= 1e-12 * scale:
        raise AftcError(f"{name} must be positive definite (smallest eigenvalue {lam:.3g})")
    return W


def validate_weights(Q: Any, R: Any, n: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Check the LQ weights of (19): Q symmetric PSD n x n, R symmetric PD m x m."""
    return _weight("Q", Q, n, definite=False), _weight("R", R, m, definite=True)


def check_plant(A: Any, B: Any) -> tuple[np.ndarray, np.ndarray]:
    """A finite n x n and B finite n x m (the plant x' = A x + B u of (1))."""
    A = matrix("A", A)
    if A.shape[0] != A.shape[1]:
        raise AftcError(f"A must be square, got {A.shape[0]}x{A.shape[1]}")
    return A, matrix("B", B, (A.shape[0], None))


def model_based_gain(A: Any, B: Any, Q: Any, R: Any) -> tuple[np.ndarray, np.ndarray]:
    """K_t = R^-1 B^T P_t (20) with P_t from the Riccati equation (19) (scipy CARE): (K, P)."""
    A, B = check_plant(A, B)
    Q, R = validate_weights(Q, R, A.shape[0], B.shape[1])
    try:
        P = sla.solve_continuous_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        msg = " ".join(str(exc).split())
        raise AftcError(f"Riccati equation (19) has no stabilising solution: {msg}") from None
    return np.linalg.solve(R, B.T @ P), P


def relative_gain_error(K: Any, K_ref: Any) -> float:
    """||K - K_ref||_F / ||K_ref||_F."""
    K, K_ref = np.asarray(K, float), np.asarray(K_ref, float)
    if K.shape != K_ref.shape:
        raise AftcError(f"gain shapes differ: {K.shape} vs {K_ref.shape}")
    return float(np.linalg.norm(K - K_ref) / np.linalg.norm(K_ref))
