"""The law's arithmetic, written once: (23), (26)-(28) and the estimates' laws (30)-(31).

Plain numba-compatible functions. The compiled frame (:mod:`aftc_jsb.loop.kernel`) and the
readable reference classes (:mod:`aftc_jsb.loop.law`) both call them, so an edit here
changes every path. Errata applied (docs/errata.md): item 1 (k4_hat**2 in (27)), item 2
(r5 ||R K_t x||**2 in (31)/(33)), item 3 ((30)-(31) are the laws of the estimates).

A gain stack ``M`` has shape (2, m, n): ``M[GAIN_K] = K_t`` and ``M[GAIN_RK] = R K_t``.
The terms array has shape (3, m): rows K1, K2, K3 of (23).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

LAW_NONE, LAW_LQR, LAW_ADAPTIVE, LAW_EXTERNAL = 0, 1, 2, 3  # external: u from a Python law
LAW_KINDS = {"none": LAW_NONE, "lqr": LAW_LQR, "adaptive": LAW_ADAPTIVE}
GAIN_K, GAIN_RK = 0, 1
TERM_K1, TERM_K2, TERM_K3 = 0, 1, 2
SERIES_BELOW = 1e-6
"""Below this r gamma dt, (1 - e^-a)/a uses its series (no division blow-up)."""
DEFAULT_BOUND = 1e9
"""Default overflow bound on k4_hat and k5_hat."""


@njit(cache=True)
def one_minus_exp_over(a: float) -> float:
    """(1 - e^-a) / a for a >= 0, with its series near 0."""
    if a < SERIES_BELOW:
        return 1.0 - 0.5 * a + a * a / 6.0
    return -math.expm1(-a) / a


@njit(cache=True)
def norm_rkx(M: np.ndarray, x: np.ndarray) -> float:
    """||R K_t x||, the signal of (27), (28), (30), (31)."""
    s2 = 0.0
    for j in range(M.shape[1]):
        acc = 0.0
        for i in range(M.shape[2]):
            acc += M[GAIN_RK, j, i] * x[i]
        s2 += acc * acc
    return math.sqrt(s2)


@njit(cache=True)
def control_terms(
    kind: int,
    M: np.ndarray,
    x: np.ndarray,
    eps: float,
    k4_hat: float,
    k5_hat: float,
    gamma: float,
    terms: np.ndarray,
    u: np.ndarray,
) -> tuple[float, bool]:
    """u = K1 + K2 + K3 (23) into ``u``, the terms into ``terms``; returns (||R K_t x||, finite).

    Adaptive: K1 = -eps K_t x (26), K2 = -(k4_hat**2 / (k4_hat s + gamma)) R K_t x (27,
    erratum 1), K3 = -(1/2) k5_hat R K_t x (28). LQR: K1 = -K_t x (20), K2 = K3 = 0.
    None: u = 0. A non-finite u is never returned: u = 0 and finite = False.
    """
    m = u.shape[0]
    for j in range(m):
        terms[TERM_K1, j] = terms[TERM_K2, j] = terms[TERM_K3, j] = u[j] = 0.0
    if kind == LAW_NONE:
        return math.nan, True
    adaptive = kind == LAW_ADAPTIVE
    s = norm_rkx(M, x) if adaptive else math.nan
    c1 = -eps if adaptive else -1.0
    c2 = -(k4_hat * k4_hat) / (k4_hat * s + gamma) if adaptive else 0.0
    c3 = -0.5 * k5_hat if adaptive else 0.0
    total = 0.0
    for j in range(m):
        kx = 0.0
        rkx = 0.0
        for i in range(x.shape[0]):
            kx += M[GAIN_K, j, i] * x[i]
            rkx += M[GAIN_RK, j, i] * x[i]
        terms[TERM_K1, j] = c1 * kx
        terms[TERM_K2, j] = c2 * rkx
        terms[TERM_K3, j] = c3 * rkx
        u[j] = terms[TERM_K1, j] + terms[TERM_K2, j] + terms[TERM_K3, j]
        total += u[j] * u[j]
    if not math.isfinite(total):  # also catches |u| > 1e154
        for j in range(m):
            u[j] = 0.0
        return s, False
    return s, True


@njit(cache=True)
def estimate_step(k_hat: float, r: float, gamma: float, dt: float, drive: float) -> float:
    """One frame of dk/dt = -r gamma k + r drive, exact for x and gamma held over dt.

    (30): drive = 2 ||R K_t x|| for k4_hat; (31): drive = ||R K_t x||**2 for k5_hat.
    k(t + dt) = k e^-a + r drive dt (1 - e^-a)/a with a = r gamma dt.
    """
    a = r * gamma * dt
    return k_hat * math.exp(-a) + r * drive * dt * one_minus_exp_over(a)


@njit(cache=True)
def advance_estimates(
    k4_hat: float, k5_hat: float, s: float, r4: float, r5: float, gamma: float, dt: float
) -> tuple[float, float]:
    """(k4_hat, k5_hat) after one frame of (30)-(31) with s = ||R K_t x|| held."""
    return (
        estimate_step(k4_hat, r4, gamma, dt, 2.0 * s),
        estimate_step(k5_hat, r5, gamma, dt, s * s),
    )


@njit(cache=True)
def estimate_ok(k_hat: float, bound: float) -> bool:
    """An estimate is usable: finite and not above ``bound``."""
    return math.isfinite(k_hat) and k_hat <= bound


def divergence_message(k4_hat: float, k5_hat: float, bound: float) -> str:
    """The one message for diverging estimates (the caller appends the time once)."""
    parts = []
    for name, v in (("k4_hat", k4_hat), ("k5_hat", k5_hat)):
        if not math.isfinite(v):
            parts.append(f"{name} became {v}")
        elif v > bound:
            parts.append(f"{name} = {v:.3g} exceeded the bound {bound:.3g}")
    if not parts:
        return "non-finite control u (non-finite or overflowing x)"
    return f"adaptive estimates diverged ({'; '.join(parts)})"
