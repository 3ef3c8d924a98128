"""The linear reference plant: exact zero-order-hold discretisation of ``x' = A x + B u``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from aftc_jsb.errors import AftcError


@dataclass(frozen=True)
class DiscretePlant:
    """``x_{k+1} = Phi x_k + Gamma u_k`` for inputs held over each frame (exact ZOH)."""

    Phi: np.ndarray
    Gamma: np.ndarray
    dt: float


def zoh(
    A: np.ndarray, B: np.ndarray, dt: float, c: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact ZOH (Phi, Gamma, c_d) of ``x' = A x + B u + c`` over one interval dt: the matrix
    exponential of ``[[A, B, c], [0, 0, 0]] dt``."""
    A, B = np.atleast_2d(np.asarray(A, float)), np.asarray(B, float)
    if B.ndim == 1:  # a single input given as a vector
        B = B.reshape(-1, 1)
    n, m = B.shape
    if A.shape != (n, n):
        raise AftcError(f"A must be {n}x{n} to match B ({n}x{m}), got {A.shape}")
    c = np.zeros(n) if c is None else np.asarray(c, dtype=float).reshape(n)
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B)) and np.all(np.isfinite(c))):
        raise AftcError("A, B and c must be finite")
    if not (dt > 0 and np.isfinite(dt)):
        raise AftcError(f"dt must be positive and finite, got {dt}")
    M = np.zeros((n + m + 1, n + m + 1))
    M[:n, :n], M[:n, n : n + m], M[:n, -1] = A, B, c
    E = expm(M * dt)
    return E[:n, :n].copy(), E[:n, n : n + m].copy(), E[:n, -1].copy()


def discretize(A: np.ndarray, B: np.ndarray, dt: float) -> DiscretePlant:
    """The linear reference for inputs held over each frame (exact ZOH, :func:`zoh`)."""
    Phi, Gamma, _ = zoh(A, B, dt)
    return DiscretePlant(Phi=Phi, Gamma=Gamma, dt=float(dt))


def simulate(plant: DiscretePlant, x0: np.ndarray, U: np.ndarray) -> np.ndarray:
    """States x_0 .. x_N for held inputs U (N, m): returns (N + 1, n)."""
    X = np.empty((len(U) + 1, plant.Phi.shape[0]))
    X[0] = x0
    for k, u in enumerate(U):
        X[k + 1] = plant.Phi @ X[k] + plant.Gamma @ u
    return X
