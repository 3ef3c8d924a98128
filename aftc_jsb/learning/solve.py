"""``learn``: K_t = R^-1 B^T P_t (20) from learning data by VI or PI, checked once for both."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from aftc_jsb.errors import AftcError
from aftc_jsb.learning.data import LearningData, implied_model
from aftc_jsb.learning.pi import policy_iteration
from aftc_jsb.learning.result import LearnResult, SolverOutput
from aftc_jsb.learning.riccati import validate_weights
from aftc_jsb.learning.settings import DataOptions, LearnSettings, check_method
from aftc_jsb.learning.vi import value_iteration
from aftc_jsb.validate import matrix

METHOD_NAMES = {"vi": "value iteration", "pi": "policy iteration"}
# methods whose result must stabilise the data-implied plant (PI's K_0 may have been wrong)
MUST_STABILISE = ("pi",)


def learn(
    data: LearningData,
    Q: Any,
    R: Any,
    method: str = "vi",
    K0: Any = None,
    *,
    P0: Any = None,
    settings: LearnSettings | None = None,
    provenance: Mapping[str, Any] | None = None,
) -> LearnResult:
    """Learn K_t = R^-1 B^T P_t (20), P_t the stabilising solution of (19)/(21), from data.

    VI (default) starts from P0 (default 0, no stabilising gain needed); PI from the stabilising
    K0 (m x n).  ``settings`` (default ``LearnSettings()``) holds the stopping rules and step
    control (``LearnSettings().replace(method, tol=1e-9)`` sets the chosen method's).  Raises
    AftcError when the learner does not converge, P_t is indefinite, or the PI result does not
    stabilise.
    """
    t0 = time.perf_counter()
    if not isinstance(data, LearningData):
        raise AftcError("learn() needs LearningData from build_learning_data()")
    method = check_method(method)
    st = settings if settings is not None else LearnSettings()
    if not isinstance(st, LearnSettings):
        raise AftcError(f"settings must be a LearnSettings, got {type(st).__name__}")
    n, m = data.n, data.m
    Q, R = validate_weights(Q, R, n, m)
    if method == "vi":
        P0 = np.zeros((n, n)) if P0 is None else _check_P0(P0, n)
        out = value_iteration(data, Q, R, P0, st)
        if K0 is not None:
            out.notes.insert(0, "K0 ignored by value iteration")
    else:
        if K0 is None:
            raise AftcError("policy iteration needs a stabilising K0 (m x n); or use method='vi'")
        out = policy_iteration(data, Q, R, matrix("K0", K0, (m, n)), st)
    return _finish(data, Q, R, out, provenance, t0)


@dataclass(frozen=True, eq=False)
class Learner:
    """Which learner runs from where, with what data: what learning from streams needs
    besides the streams and the weights (:func:`aftc_jsb.learning.augmented.learn_augmented`).

    Parameters
    ----------
    method : {"vi", "pi"}
        Value iteration (from P0) or policy iteration (from the stabilising K0).
    K0 : array_like, optional
        PI's stabilising start (m x n); ignored by VI.
    P0 : array_like, optional
        VI's start (n x n, default 0).
    settings : LearnSettings, optional
        Stopping rules and step control (default ``LearnSettings()``).
    data : DataOptions, optional
        How the learning data are built (None: the caller's default).
    """

    method: str = "vi"
    K0: Any = None
    P0: Any = None
    settings: LearnSettings | None = None
    data: DataOptions | None = None

    def learn(
        self, data: LearningData, Q: Any, R: Any, provenance: Mapping[str, Any] | None = None
    ) -> LearnResult:
        """:func:`learn` on ``data`` with this method, start and settings."""
        return learn(
            data,
            Q,
            R,
            self.method,
            self.K0,
            P0=self.P0,
            settings=self.settings,
            provenance=provenance,
        )


def _finish(
    data: LearningData,
    Q: np.ndarray,
    R: np.ndarray,
    out: SolverOutput,
    provenance: Mapping[str, Any] | None,
    t0: float,
) -> LearnResult:
    """The checks and diagnostics shared by VI and PI, then the LearnResult (t0: start time)."""
    name = METHOD_NAMES[out.method]
    if not out.converged:
        last = out.history[-1] if out.history else math.nan
        raise AftcError(
            f"{name} did not converge in {out.iterations} iterations "
            f"(last |P_k+1 - P_k| = {last:.3g}); raise {out.method}_max_iter or {out.method}_tol"
        )
    lam = np.linalg.eigvalsh(out.P)
    if lam[0] < -1e-9 * abs(lam[-1]):
        raise AftcError(
            f"{name} converged to an indefinite P (eigenvalue {lam[0]:.3g}): data "
            "inconsistent with a linear plant"
        )
    offset = None
    if out.pd is not None and np.linalg.cond(out.P) < 1e12:
        offset = np.linalg.solve(out.P, out.pd)
    A, B = implied_model(data)
    cl = float(np.linalg.eigvals(A - B @ out.K).real.max())
    notes = [*data.notes, *out.notes]
    if cl >= 0:
        if out.method in MUST_STABILISE:
            raise AftcError(
                f"{name} result does not stabilise the data-implied plant (max Re eig "
                f"{cl:.3g}); K_0 not stabilising; use method='vi'"
            )
        notes.append(f"K_t does not stabilise the data-implied plant (max Re eig {cl:.3g})")
    return LearnResult(
        K=out.K,
        P=out.P,
        Q=Q,
        R=R,
        method=out.method,
        iterations=int(out.iterations),
        converged=True,
        residuals=[float(r) for r in out.residuals],
        condition_number=float(data.condition_number),
        rank=int(data.rank),
        rank_needed=int(data.rank_needed),
        n_intervals=data.n_intervals,
        interval_s=data.interval_s,
        state_names=data.state_names,
        input_names=data.input_names,
        units=dict(data.units),
        provenance={**data.provenance, **dict(provenance or {})},
        history=[float(h) for h in out.history],
        affine=data.affine,
        quadrature=data.quadrature,
        window=data.window,
        offset=offset,
        closed_loop_max_real=cl,
        elapsed_s=time.perf_counter() - t0,
        notes=notes,
    )


def _check_P0(P0: Any, n: int) -> np.ndarray:
    """A finite, symmetric, positive semidefinite n x n start P_0 of value iteration."""
    P0 = matrix("P0", P0, (n, n))
    scale = max(float(np.abs(P0).max()), 1e-300)
    if np.abs(P0 - P0.T).max() > 1e-10 * scale:
        raise AftcError("P0 must be symmetric")
    if np.linalg.eigvalsh(P0)[0] < -1e-12 * scale:
        raise AftcError("P0 must be positive semidefinite")
    return 0.5 * (P0 + P0.T)
