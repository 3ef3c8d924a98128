"""The weights of the paper's cost on the augmented state xi = [x; z] (integral action):
light (numpy only), for the scenario stage that checks them and the learners that use them."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["DEFAULT_X_WEIGHT", "DEFAULT_Z_WEIGHT", "augmented_q"]

DEFAULT_X_WEIGHT = 10.0  # the paper's Q = 10 I5 on x (section 4)
# Weight on each integral, per (unit of z)^2: with Q_x = 10 I and R = I it leaves the slowest
# closed-loop eigenvalue of the cvf Jacobian where the plain LQR has it (-0.18 vs -0.179 1/s)
# and removes the height offset of the paper's G(0) bias within 20 s (docs/integral_action.md).
DEFAULT_Z_WEIGHT = 1.0


def augmented_q(Q: Any, q: int, z_weight: float = DEFAULT_Z_WEIGHT) -> np.ndarray:
    """Q_aug = diag(Q, z_weight I_q) on xi = [x; z] (Q itself when q = 0).

    Examples
    --------
    >>> augmented_q(10.0 * np.eye(2), 1).diagonal().tolist()
    [10.0, 10.0, 1.0]
    """
    Q = np.asarray(Q, dtype=float)
    if not q:
        return Q
    n = len(Q)
    W = np.zeros((n + q, n + q))
    W[:n, :n], W[n:, n:] = Q, float(z_weight) * np.eye(q)
    return W
