"""The sampled-data bound of the adaptive law: how large the law's effective gain may grow
before the ZOH loop leaves the unit circle, and the slowest frame rate a scenario survives.

The law (23) is u = -(eps K_t + c R K_t) x with the effective multiplier
c = k4_hat**2 / (k4_hat ||R K_t x|| + gamma) + k5_hat / 2 of (27)-(28). With faults rho
(eq. 17) and inputs held over each frame, the loop is x_{k+1} = (Phi - Gamma rho (eps K_t +
c R K_t)) x_k. :func:`gain_bound` finds the largest c for which that matrix stays inside the
unit circle for every c' in [0, c]. With integral action the plant is the augmented one of
:func:`loop_model`, x being xi = [x; z].
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from aftc_jsb.learning.augmented import augmented_model
from aftc_jsb.plant.linear_plant import discretize

SCAN_POINTS = 400  # log-spaced probes of c in [C_MIN, C_MAX] before the bisection
C_MIN, C_MAX = 1e-4, 1e6
BISECTIONS = 60


def loop_model(A: np.ndarray, B: np.ndarray, integral: tuple[str, ...] = ()
               ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(A, B), or with integral action ([[A, 0], [C, 0]], [[B], [0]]) for xi = [x; z]; its ZOH
    is within O(dt^2) of the loop's trapezoid integrator (``equations.integrator_step``)."""
    if not integral:
        return np.asarray(A, dtype=float), np.asarray(B, dtype=float)
    return augmented_model(A, B, integral)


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

    def radius(c: float) -> float:
        return spectral_radius(plant.Phi, plant.Gamma, rho, K, RK, eps, c)

    return _scan(radius, segment, rho, rate_hz)


@dataclass(frozen=True)
class LaggedLoop:
    """The ZOH model with first-order actuator lags at one frame rate: z_{k+1} = Phi z_k +
    Gamma u, the first ``n`` states being the model's own (the lags' follow)."""

    Phi: np.ndarray
    Gamma: np.ndarray
    n: int
    rate_hz: float


def lagged_delayed_loop(A: np.ndarray, B: np.ndarray, lags: np.ndarray, rate_hz: float
                        ) -> LaggedLoop:  # fmt: skip
    """The model with first-order actuator lags (rad/s; inf: none) at the frame rate; the
    loop closes through one frame of delay (:func:`delayed_radius`)."""
    lags = np.asarray(lags, dtype=float)
    n, m = B.shape
    lagged = [j for j in range(m) if math.isfinite(lags[j])]
    Ac = np.zeros((n + len(lagged), n + len(lagged)))
    Bc = np.zeros((n + len(lagged), m))
    Ac[:n, :n] = A
    for i, j in enumerate(lagged):
        Ac[:n, n + i] = B[:, j]
        Ac[n + i, n + i] = -lags[j]
        Bc[n + i, j] = lags[j]
    for j in set(range(m)) - set(lagged):
        Bc[:n, j] = B[:, j]
    plant = discretize(Ac, Bc, 1.0 / rate_hz)
    return LaggedLoop(plant.Phi, plant.Gamma, n, rate_hz)


def delayed_radius(Phi: np.ndarray, Gamma: np.ndarray, n: int, rho: np.ndarray,
                   gain: np.ndarray) -> float:  # fmt: skip
    """Spectral radius of z_{k+1} = Phi z_k + Gamma rho u_{k-1}, u_k = -gain x_k."""
    nz, m = Gamma.shape
    M = np.zeros((nz + m, nz + m))
    M[:nz, :nz] = Phi
    M[:nz, nz:] = Gamma @ np.diag(rho)
    M[nz:, :n] = -gain
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def gain_bound_actuators(loop: LaggedLoop, K: np.ndarray, R: np.ndarray, rho: np.ndarray,
                         eps: float, segment: str = "") -> GainBound:  # fmt: skip
    """:func:`gain_bound` for the loop the 6-DOF closes: the actuator lags and JSBSim's
    one-frame delay included (rate and position limits are not: they are not linear).
    ``loop``: :func:`lagged_delayed_loop` of the model at the frame rate (one for every
    segment of a schedule)."""
    RK, rho = R @ K, np.asarray(rho, dtype=float)

    def radius(c: float) -> float:
        return delayed_radius(loop.Phi, loop.Gamma, loop.n, rho, eps * K + c * RK)

    return _scan(radius, segment, rho, loop.rate_hz)


def _scan(radius: Callable[[float], float], segment: str, rho: np.ndarray,
          rate_hz: float) -> GainBound:  # fmt: skip
    """The largest c with radius(c') < 1 on [0, c]: a log scan, then bisection."""
    r0 = radius(0.0)
    if r0 >= 1.0:
        return GainBound(segment, tuple(rho), rate_hz, 0.0, r0)
    lo = 0.0
    for c in np.geomspace(C_MIN, C_MAX, SCAN_POINTS):
        if radius(float(c)) >= 1.0:
            return GainBound(
                segment, tuple(rho), rate_hz, _bisect(lambda v: radius(v) < 1.0, lo, float(c)), r0
            )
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
