"""Coordinates of symmetric matrices: the unknowns of P_t in the Riccati equation (19).

``svec`` coordinates of a symmetric n x n matrix are its upper-triangle entries (row-major
``triu_indices`` order); ``phi(S)`` is the row with phi(S) . svec(P) = <S, P> (weights 1 on the
diagonal, 2 off it).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np


def n_sym(n: int) -> int:
    """Number of svec unknowns of a symmetric n x n matrix: n(n+1)/2."""
    return n * (n + 1) // 2


@lru_cache(maxsize=32)
def triu(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Read-only row and column indices of the upper triangle, in svec order."""
    iu, ju = np.triu_indices(n)
    iu.flags.writeable = ju.flags.writeable = False
    return iu, ju


@lru_cache(maxsize=32)
def phi_weights(n: int) -> np.ndarray:
    """Read-only inner-product weights of svec coordinates: 1 on the diagonal, 2 off it."""
    iu, ju = triu(n)
    w = np.where(iu == ju, 1.0, 2.0)
    w.flags.writeable = False
    return w


def svec(S: np.ndarray) -> np.ndarray:
    """Upper-triangle coordinates of a symmetric matrix (the unknowns of P_t in (19))."""
    iu, ju = triu(S.shape[-1])
    return S[..., iu, ju]


def unsvec(p: np.ndarray, n: int) -> np.ndarray:
    """Symmetric n x n matrix from its upper-triangle coordinates."""
    iu, ju = triu(n)
    S = np.zeros((n, n))
    S[iu, ju] = p
    S[ju, iu] = p
    return S


def phi(S: np.ndarray) -> np.ndarray:
    """Rows phi(S) with phi(S) . svec(P) = <S, P> for symmetric P (S: (..., n, n))."""
    n = S.shape[-1]
    iu, ju = triu(n)
    Ssym = 0.5 * (S + np.swapaxes(S, -1, -2))
    return Ssym[..., iu, ju] * phi_weights(n)
