"""The sampled-data bound of the adaptive law: how large the law's effective gain may grow
before the ZOH loop leaves the unit circle, and the slowest frame rate a scenario survives.

The law (23) is u = -(eps K_t + c R K_t) x with the effective multiplier
c = k4_hat**2 / (k4_hat ||R K_t x|| + gamma) + k5_hat / 2 of (27)-(28). With faults rho
(eq. 17) and inputs held over each frame, the loop is x_{k+1} = (Phi - Gamma rho (eps K_t +
c R K_t)) x_k. :func:`gain_bound` finds the largest c for which that matrix stays inside the
unit circle for every c' in [0, c].
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from aftc_jsb.plant.linear_plant import discretize

SCAN_POINTS = 400  # log-spaced probes of c in [C_MIN, C_MAX] before the bisection
C_MIN, C_MAX = 1e-4, 1e6
BISECTIONS = 60


def spectral_radius(Phi: np.ndarray, Gamma: np.ndarray, rho: np.ndarray, K: np.ndarray,
                    RK: np.ndarray, eps: float, c: float) -> float:  # fmt: skip
    """max |eig(Phi - Gamma rho (eps K_t + c R K_t))|."""
    closed = Phi - Gamma @ np.diag(rho) @ (eps * K + c * RK)
    return float(np.max(np.abs(np.linalg.eigvals(closed))))


@dataclass(frozen=True)
class GainBound:
    """The bound for one (R, K_t) segment and one fault state at one rate."""

    segment: str
    rho: tuple[float, ...]
    rate_hz: float
    c_max: float  # inf: stable for every probed c; 0: unstable already at c = 0
    radius_at_zero: float

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dict."""
        return {
            "segment": self.segment,
            "rho": list(self.rho),
            "rate_hz": self.rate_hz,
            "c_max": self.c_max if math.isfinite(self.c_max) else None,
            "radius_at_c0": self.radius_at_zero,
        }


def gain_bound(A: np.ndarray, B: np.ndarray, K: np.ndarray, R: np.ndarray, rho: np.ndarray,
               eps: float, rate_hz: float, segment: str = "") -> GainBound:  # fmt: skip
    """The largest c keeping the sampled loop stable on [0, c] (log scan, then bisection)."""
    plant = discretize(A, B, 1.0 / rate_hz)
    RK = R @ K
    rho = np.asarray(rho, dtype=float)

    def stable(c: float) -> bool:
        return spectral_radius(plant.Phi, plant.Gamma, rho, K, RK, eps, c) < 1.0

    r0 = spectral_radius(plant.Phi, plant.Gamma, rho, K, RK, eps, 0.0)
    if r0 >= 1.0:
        return GainBound(segment, tuple(rho), rate_hz, 0.0, r0)
    lo = 0.0
    for c in np.geomspace(C_MIN, C_MAX, SCAN_POINTS):
        if not stable(float(c)):
            return GainBound(segment, tuple(rho), rate_hz, _bisect(stable, lo, float(c)), r0)
        lo = float(c)
    return GainBound(segment, tuple(rho), rate_hz, math.inf, r0)


def _bisect(stable: Callable[[float], bool], lo: float, hi: float) -> float:
    """The boundary between a stable ``lo`` and an unstable ``hi``."""
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def effective_multiplier(k4: np.ndarray, k5: np.ndarray, s: np.ndarray, gamma: np.ndarray
                         ) -> np.ndarray:  # fmt: skip
    """c(t) = k4_hat**2 / (k4_hat ||R K_t x|| + gamma) + k5_hat / 2, from a run's log."""
    with np.errstate(all="ignore"):
        return k4 * k4 / (k4 * s + gamma) + 0.5 * k5


def min_surviving_rate(survives: Callable[[float], bool], lo: float = 20.0,
                       hi: float = 10_000.0, rel_tol: float = 0.02) -> float | None:  # fmt: skip
    """The smallest rate in [lo, hi] at which ``survives(rate)`` holds, by bisection on
    log(rate) to ``rel_tol``; None if even ``hi`` fails. Assumes survival is monotone in
    the rate (checked at the ends only)."""
    if not survives(hi):
        return None
    if survives(lo):
        return lo
    while hi / lo > 1.0 + rel_tol:
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if survives(mid) else (mid, hi)
    return hi
