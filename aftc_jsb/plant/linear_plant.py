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


def discretize(A: np.ndarray, B: np.ndarray, dt: float) -> DiscretePlant:
    """Exact ZOH via the matrix exponential of ``[[A, B], [0, 0]] dt``."""
    A, B = np.atleast_2d(np.asarray(A, float)), np.atleast_2d(np.asarray(B, float))
    n, m = B.shape
    if A.shape != (n, n):
        raise AftcError(f"A must be {n}x{n} to match B ({n}x{m}), got {A.shape}")
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))) or dt <= 0:
        raise AftcError("A and B must be finite and dt positive")
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = expm(M * dt)
    return DiscretePlant(Phi=E[:n, :n].copy(), Gamma=E[:n, n:].copy(), dt=float(dt))


def simulate(plant: DiscretePlant, x0: np.ndarray, U: np.ndarray) -> np.ndarray:
    """States x_0 .. x_N for held inputs U (N, m): returns (N + 1, n)."""
    X = np.empty((len(U) + 1, plant.Phi.shape[0]))
    X[0] = x0
    for k, u in enumerate(U):
        X[k + 1] = plant.Phi @ X[k] + plant.Gamma @ u
    return X
