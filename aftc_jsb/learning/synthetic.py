"""Synthetic learning streams from a known linear plant x' = A x + B u (+ d), exact under ZOH.

The tests and the learning benchmark share these: an exact zero-order-hold simulation (expm of
[[A, B, d], [0, 0, 0]]) with the input held over each frame, a multisine exploration, the exact
per-frame integrals (expm of the Kronecker-sum generator) and two example plants.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from scipy.linalg import expm

from aftc_jsb.errors import AftcError
from aftc_jsb.learning.data import IntervalIntegrals, LearningData, learning_data_from_integrals
from aftc_jsb.learning.riccati import check_plant
from aftc_jsb.units import DEG_TO_RAD
from aftc_jsb.validate import integer, matrix, positive, vector


class SyntheticStreams(NamedTuple):
    """Logged-streams-like arrays: t (N,), X (N, n), U (N, m); U[k] held over [t_k, t_k+1)."""

    t: np.ndarray
    X: np.ndarray
    U: np.ndarray

    def to_frame(self, state_names: Sequence[str], input_names: Sequence[str]) -> Any:
        """A streams DataFrame with columns t, x_<state>, u_<input> (what streams_arrays reads)."""
        import pandas as pd

        cols: dict[str, np.ndarray] = {"t": self.t}
        cols.update({f"x_{s}": self.X[:, i] for i, s in enumerate(state_names)})
        cols.update({f"u_{s}": self.U[:, j] for j, s in enumerate(input_names)})
        return pd.DataFrame(cols)


def multisine(
    n_frames: int,
    m: int,
    dt: float,
    seed: int = 0,
    *,
    wmin: float = 0.3,
    wmax: float = 25.0,
    n_sines: int = 8,
    amp: float = 1.0,
) -> np.ndarray:
    """Sum of ``n_sines`` sinusoids per input (log-spread in [wmin, wmax] rad/s, random phases)."""
    n_frames, m = integer("n_frames", n_frames, 1), integer("m", m, 1)
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames) * positive("dt", dt)
    E = np.zeros((n_frames, m))
    for j in range(m):
        w = np.exp(rng.uniform(np.log(wmin), np.log(wmax), n_sines))
        ph = rng.uniform(0.0, 2.0 * np.pi, n_sines)
        E[:, j] = amp * np.sin(np.outer(t, w) + ph).sum(axis=1) / np.sqrt(n_sines)
    return E


def _checked_run(A: Any, B: Any, E: Any, Kb: Any, x0: Any) -> tuple[np.ndarray, ...]:
    """(A, B, E, Kb, x0) of a synthetic run, checked; Kb and x0 default to zeros."""
    A, B = check_plant(A, B)
    n, m = B.shape
    E = matrix("E", E, (None, m))
    Kb = np.zeros((m, n)) if Kb is None else matrix("Kb", Kb, (m, n))
    return A, B, E, Kb, np.zeros(n) if x0 is None else vector("x0", x0, n)


def zoh_simulate(
    A: Any,
    B: Any,
    dt: float,
    E: Any,
    Kb: Any = None,
    *,
    d: Any = None,
    x0: Any = None,
) -> SyntheticStreams:
    """Exact ZOH simulation of x' = A x + B u + d from x0 (default 0), u_k = E_k - Kb x_k."""
    A, B, E, Kb, x = _checked_run(A, B, E, Kb, x0)
    n, m = B.shape
    F = np.zeros((n + m + 1, n + m + 1))
    F[:n, :n], F[:n, n : n + m] = A, B
    if d is not None:
        F[:n, n + m] = vector("d", d, n)
    M = expm(F * positive("dt", dt))
    Phi, Gam, Gd = M[:n, :n], M[:n, n : n + m], M[:n, n + m]
    X, U = np.zeros((E.shape[0], n)), np.zeros_like(E)
    for k in range(E.shape[0]):
        X[k] = x
        U[k] = E[k] - Kb @ x
        x = Phi @ x + Gam @ U[k] + Gd
    return SyntheticStreams(np.arange(E.shape[0]) * dt, X, U)


def exact_frame_integrals(
    A: Any, B: Any, dt: float, X: np.ndarray, U: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Exact per-frame int x x^T and int x u^T (u held, d = 0) from expm of the Kronecker sum."""
    A, B = check_plant(A, B)
    n, m = B.shape
    q = n + m
    F = np.zeros((q, q))
    F[:n, :n], F[:n, n:] = A, B
    FF = np.kron(F, np.eye(q)) + np.kron(np.eye(q), F)
    big = np.zeros((2 * q * q, 2 * q * q))
    big[: q * q, : q * q], big[: q * q, q * q :] = FF, np.eye(q * q)
    Psi = expm(big * positive("dt", dt))[: q * q, q * q :]
    Z = np.hstack([X[:-1], U[:-1]])
    IZZ = ((Z[:, :, None] * Z[:, None, :]).reshape(len(Z), q * q) @ Psi.T).reshape(-1, q, q)
    return IZZ[:, :n, :n], IZZ[:, :n, n:]


def exact_learning_data(
    A: Any, B: Any, dt: float, streams: SyntheticStreams, interval_frames: int = 60
) -> LearningData:
    """LearningData (no affine term) from exact interval integrals, intervals back to back."""
    t, X, U = streams
    fxx, fxu = exact_frame_integrals(A, B, dt, X, U)
    L = integer("interval_frames", interval_frames, 1)
    a = np.arange(0, len(t) - 1 - L, L)
    b = a + L
    n, m = fxu.shape[1:]
    cxx = np.concatenate([np.zeros((1, n, n)), np.cumsum(fxx, axis=0)])
    cxu = np.concatenate([np.zeros((1, n, m)), np.cumsum(fxu, axis=0)])
    integrals = IntervalIntegrals(X[a], X[b], cxx[b] - cxx[a], cxu[b] - cxu[a], t[b] - t[a])
    return learning_data_from_integrals(integrals, dt=float(dt))


def approach_aircraft() -> tuple[np.ndarray, np.ndarray]:
    """Longitudinal final-approach-like model: x = [dv m/s, dalpha, dq, dtheta deg, dh m].

    Short period (-0.95 +/- 1.39j), lightly damped phugoid, and an integrating height (eigenvalue
    exactly 0), u = [de deg, dc deg, dp %].
    """
    A = np.array(
        [
            [-0.04, 0.10, 0.0, -9.81 * DEG_TO_RAD, 0.0],
            [-0.20, -0.70, 1.0, 0.0, 0.0],
            [0.01, -2.0, -1.2, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0, 0.0],
            [-0.061, -70 * DEG_TO_RAD, 0.0, 70 * DEG_TO_RAD, 0.0],
        ]
    )
    B = np.array(
        [
            [0.0, -0.01, 0.05],
            [-0.05, -0.40, -0.01],
            [-2.5, 0.3, 0.02],
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
        ]
    )
    return A, B


def random_unstable(seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Seeded random 5x3 plant (seed 3: three unstable eigenvalues)."""
    rng = np.random.default_rng(seed)
    return 0.8 * rng.normal(size=(5, 5)), rng.normal(size=(5, 3))


def rules_simulate(
    A: Any,
    B: Any,
    dt: float,
    E: Any,
    Kb: Any = None,
    *,
    x0: Any = None,
    scheme: Any = None,
) -> SyntheticStreams:
    """x' = A x + B u in the paper's states advanced by JSBSim's integration rules, not a ZOH.

    Each frame's derivative ``d_k = A x_k + B u_k`` (``u_k = E_k - Kb x_k``) enters the rules of
    :mod:`aftc_jsb.sysid.integration`: dq by the rotational-rate rule, dtheta by the attitude rule
    on the old dq, dv and the flight-path angle (dtheta - dalpha) by the translational-rate rule,
    dh by the position rule on its own row; histories start filled with the first frame, as
    JSBSim's do.
    """
    from aftc_jsb.sysid.integration import PROPERTIES, IntegratorScheme

    A, B, E, Kb, x = _checked_run(A, B, E, Kb, x0)
    n = A.shape[0]
    if n != 5:
        raise AftcError(f"rules_simulate is for the paper's five states, got n = {n}")
    scheme = scheme or IntegratorScheme()
    beta = {g: scheme.weights(g) for g in PROPERTIES}
    X, U = np.zeros((E.shape[0], n)), np.zeros_like(E)
    hist: dict[str, list[float]] = {}
    for k in range(E.shape[0]):
        X[k], U[k] = x, E[k] - Kb @ x
        d = A @ x + B @ U[k]
        now = {"v": d[0], "g": x[2] - d[1], "q": d[2], "th": x[2], "h": d[4]}
        for key, value in now.items():
            hist[key] = [value] * 5 if k == 0 else [value, *hist[key][:4]]
        step = {
            key: dt * float(np.dot(beta[group], hist[key][: len(beta[group])]))
            for key, group in (("v", "translational_rate"), ("g", "translational_rate"),
                               ("q", "rotational_rate"), ("th", "rotational_position"),
                               ("h", "translational_position"))
        }  # fmt: skip
        gamma = x[3] - x[1] + step["g"]
        x = np.array([x[0] + step["v"], 0.0, x[2] + step["q"], x[3] + step["th"], x[4] + step["h"]])
        x[1] = x[3] - gamma
    return SyntheticStreams(np.arange(E.shape[0]) * dt, X, U)
