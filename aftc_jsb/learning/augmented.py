"""Integral action, learning side: K_aug = [K_x, K_z] for xi = [x; z], z = int C x dt, off-policy.

The integrator states z (default ``int_dh``, optionally ``int_dv``) are computed from the logged
x of each episode (restarting at z = 0 at every episode start) with the learner's quadrature,
appended to the streams, and the unmodified learner (``learn``, VI or PI) solves (19)-(21) for
the augmented plant xi' = [[A, 0], [C, 0]] xi + [[B], [0]] u: neither A nor B is used.  The
derivation, the conditioning and the measured accuracy are in docs/integral_action.md.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from aftc_jsb.errors import AftcError
from aftc_jsb.learning.data import (
    PAPER_INPUT_NAMES,
    PAPER_STATE_NAMES,
    LearningData,
    build_learning_data,
    default_units,
    episode_bounds,
    implied_model,
    streams_arrays,
)
from aftc_jsb.learning.result import LearnResult
from aftc_jsb.learning.riccati import check_plant, validate_weights
from aftc_jsb.learning.settings import QUADRATURES, DataOptions, learner_options
from aftc_jsb.learning.solve import Learner
from aftc_jsb.learning.weights import DEFAULT_X_WEIGHT, DEFAULT_Z_WEIGHT
from aftc_jsb.paper import Channels

DEFAULT_INTEGRATE: tuple[str, ...] = ("dh",)
INTEGRAL_PREFIX = "int_"
# units of int s dt, by the unit of s (paper units, docs/errata.md item 9)
INTEGRAL_UNITS = {"m": "m s", "m/s": "m", "deg": "deg s", "deg/s": "deg", "%": "% s"}
EPISODE_COLUMN = "episode"  # as aftc_jsb.sysid.streams.EPISODE_COLUMN


def integral_name(state: str) -> str:
    """Name of the integral of ``state`` (``dh`` -> ``int_dh``)."""
    return f"{INTEGRAL_PREFIX}{state}"


def integral_unit(unit: str | None) -> str:
    """Unit of int s dt for s in ``unit`` (m -> m s, m/s -> m); '? s' when unknown."""
    if unit is None:
        return "? s"
    return INTEGRAL_UNITS.get(unit, f"{unit} s")


def check_integrate(integrate: Any, state_names: Sequence[str]) -> tuple[str, ...]:
    """The states to integrate, each one of ``state_names``, distinct and non-empty."""
    if isinstance(integrate, str):
        integrate = (integrate,)
    try:
        chosen = tuple(integrate)
    except TypeError:
        raise AftcError(f"integrate must be a list of state names, got {integrate!r}") from None
    available = ", ".join(state_names)
    if not chosen:
        raise AftcError(f"integrate names no state (available: {available})")
    for s in chosen:
        if not isinstance(s, str) or s not in state_names:
            raise AftcError(
                f"integrate: state {s!r} is not in the streams (available: {available})"
            )
    if len(set(chosen)) != len(chosen):
        raise AftcError(f"integrate names a state twice: {list(chosen)}")
    return chosen


def selection_matrix(integrate: Sequence[str], state_names: Sequence[str]) -> np.ndarray:
    """C (q x n) with z' = C x: one row per integrated state."""
    chosen = check_integrate(integrate, state_names)
    C = np.zeros((len(chosen), len(state_names)))
    for r, s in enumerate(chosen):
        C[r, list(state_names).index(s)] = 1.0
    return C


def _integrate_one(t: np.ndarray, Y: np.ndarray, quadrature: str) -> np.ndarray:
    """int_0^t Y dt of one episode at its frames: trapezoid, or with the O(h^2) end correction.

    Per frame, trapezoid - exact = h^2/12 [y']_frame + O(h^5); summed over the frames it is
    h^2/12 (y'(t_k) - y'(t_0)) (docs/integral_action.md, section 3), removed with the
    second-order finite-difference y' of the samples (np.gradient, edge_order=2).
    """
    h = np.diff(t)
    Z = np.zeros_like(Y)
    if t.size < 2:
        return Z
    Z[1:] = np.cumsum(0.5 * h[:, None] * (Y[1:] + Y[:-1]), axis=0)
    if quadrature == "corrected" and t.size >= 3:
        D = np.gradient(Y, t, axis=0, edge_order=2)
        Z[1:] -= np.cumsum((h * h / 12.0)[:, None] * (D[1:] - D[:-1]), axis=0)
    return Z


def integrate_episodes(
    t: Any, Y: Any, episodes: Any = None, quadrature: str = "corrected"
) -> np.ndarray:
    """z(t) = int Y dt from z = 0 at each episode start; no integral spans two episodes."""
    if quadrature not in QUADRATURES:
        raise AftcError(f"quadrature must be one of {QUADRATURES}, got {quadrature!r}")
    t, Y = np.asarray(t, dtype=float), np.asarray(Y, dtype=float)
    if Y.ndim == 1:
        Y = Y[:, None]
    if t.ndim != 1 or Y.ndim != 2 or Y.shape[0] != t.size:
        raise AftcError(f"need t (N,) and Y (N, q) of the same length, got {t.shape}, {Y.shape}")
    if not (np.isfinite(t).all() and np.isfinite(Y).all()):
        raise AftcError("t or the states to integrate have NaN/inf entries; clean the streams")
    Z = np.zeros_like(Y)
    for lo, hi in episode_bounds(episodes, t.size):
        step = np.diff(t[lo:hi])
        if (step <= 0).any():
            row = lo + 1 + int(np.flatnonzero(step <= 0)[0])
            raise AftcError(f"t must increase strictly within an episode (row {row})")
        Z[lo:hi] = _integrate_one(t[lo:hi], Y[lo:hi], quadrature)
    return Z


@dataclass(frozen=True, eq=False)
class AugmentedStreams:
    """The learner's input with the integrals appended: X = [x, z] (N, n + q), z = 0 at starts."""

    t: np.ndarray
    X: np.ndarray
    U: np.ndarray
    episodes: np.ndarray
    state_names: tuple[str, ...]  # n plant states, then the q integrals
    input_names: tuple[str, ...]
    units: dict[str, str]
    integrated: tuple[str, ...]  # the plant states integrated (z' = C x)
    C: np.ndarray  # (q, n)
    quadrature: str
    provenance: dict[str, Any]

    @property
    def q(self) -> int:
        """Number of integrator states."""
        return int(self.C.shape[0])

    @property
    def n(self) -> int:
        """Number of plant states (without the integrals)."""
        return int(self.C.shape[1])

    @property
    def Z(self) -> np.ndarray:
        """The integrator states z (N, q)."""
        return self.X[:, self.n :]

    def record(self) -> dict[str, Any]:
        """JSON-ready description of the integral action (stored in the learned result)."""
        names = self.state_names[self.n :]
        return {
            "integrated": list(self.integrated),
            "states": list(names),
            "units": {s: self.units.get(s, "?") for s in names},
            "C": self.C.tolist(),
            "z_quadrature": self.quadrature,
            "z_start": "0 at the start of each episode",
            "episodes": int(len(episode_bounds(self.episodes, self.t.size))),
        }

    def learning_data(
        self, options: DataOptions | None = None, provenance: Mapping[str, Any] | None = None
    ) -> LearningData:
        """``build_learning_data`` on [x, z] with ``options`` (default ``DataOptions()``);
        ``provenance`` is recorded beside this one's."""
        prov = {**self.provenance, **dict(provenance or {})}
        prov["integral_action"] = self.record()
        return build_learning_data(
            self.t,
            self.X,
            self.U,
            options,
            episodes=self.episodes,
            channels=Channels(self.state_names, self.input_names, self.units),
            provenance=prov,
        )


def _is_streams(source: Any) -> bool:
    """Whether ``source`` is logged 6-DOF streams (aftc_jsb.sysid.streams.Streams)."""
    from aftc_jsb.sysid.streams import Streams

    return isinstance(source, Streams)


def _default_names(k: int, paper: tuple[str, ...], prefix: str) -> tuple[str, ...]:
    """The paper's names when k matches them, else prefix1 .. prefixk (as the learner's)."""
    return paper if k == len(paper) else tuple(f"{prefix}{i + 1}" for i in range(k))


def _names(
    source: Any, state_names: Sequence[str] | None, input_names: Sequence[str] | None
) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """State and input names of ``source`` without reading its data (for checks before work)."""
    if _is_streams(source):
        meta = source.metadata
        return tuple(meta["state_names"]), tuple(meta["input_names"])
    if hasattr(source, "columns"):
        return tuple(state_names or PAPER_STATE_NAMES), tuple(input_names or PAPER_INPUT_NAMES)
    try:
        _, X, U = source
        n, m = np.shape(X)[1], np.shape(U)[1]
    except (TypeError, ValueError, IndexError):
        raise AftcError(
            "streams must be Streams, a DataFrame (t, x_*, u_*) or a (t, X, U) tuple"
        ) from None
    sn = state_names or _default_names(n, PAPER_STATE_NAMES, "x")
    un = input_names or _default_names(m, PAPER_INPUT_NAMES, "u")
    return tuple(sn), tuple(un)


def _arrays(
    source: Any, names: tuple[tuple[str, ...], tuple[str, ...]], episodes: Any
) -> tuple[np.ndarray, ...]:
    """(t, X, U, episodes) of ``source``; Streams: as the learner sees them (``learner_arrays``)."""
    sn, un = names
    if _is_streams(source):
        t, X, U = source.learner_arrays()
        ep = source.episodes() if episodes is None else episodes
    elif hasattr(source, "columns"):
        t, X, U = streams_arrays(source, sn, un)
        if episodes is None and EPISODE_COLUMN in source.columns:
            episodes = source[EPISODE_COLUMN].to_numpy()
        ep = episodes
    else:
        t, X, U = (np.asarray(v, dtype=float) for v in source)
        ep = episodes
    ep = np.zeros(len(t), dtype=np.int64) if ep is None else np.asarray(ep)
    if X.ndim != 2 or X.shape[1] != len(sn) or U.ndim != 2 or U.shape[1] != len(un):
        raise AftcError(
            f"X and U must be (N, {len(sn)}) and (N, {len(un)}), got {X.shape}, {U.shape}"
        )
    return t, X, U, ep


def augment_streams(
    source: Any,
    integrate: Sequence[str] = DEFAULT_INTEGRATE,
    *,
    episodes: Any = None,
    quadrature: str = "corrected",
    state_names: Sequence[str] | None = None,
    input_names: Sequence[str] | None = None,
    units: Mapping[str, str] | None = None,
) -> AugmentedStreams:
    """[x, z] from logged streams: z = int of the ``integrate`` states, 0 at each episode start.

    ``source``: ``Streams`` (referenced and input-delayed as ``Streams.arrays``; its episodes),
    a DataFrame with t, x_<state>, u_<input> (and an optional ``episode`` column), or (t, X, U).
    The integrals are named ``int_<state>`` (int_dh in m s, int_dv in m).  ``quadrature`` is
    the learner's (``"corrected"``: O(h^4), ``"trapezoid"``: O(h^2)).
    """
    names = _names(source, state_names, input_names)
    chosen = check_integrate(integrate, names[0])
    if quadrature not in QUADRATURES:
        raise AftcError(f"quadrature must be one of {QUADRATURES}, got {quadrature!r}")
    t, X, U, ep = _arrays(source, names, episodes)
    C = selection_matrix(chosen, names[0])
    Z = integrate_episodes(t, X @ C.T, ep, quadrature)
    base_units = dict(default_units(*names))
    if _is_streams(source):
        base_units.update(source.metadata.get("units") or {})
    base_units.update(units or {})
    znames = tuple(integral_name(s) for s in chosen)
    for s, zs in zip(chosen, znames, strict=True):
        base_units[zs] = integral_unit(base_units.get(s))
    prov: dict[str, Any] = {"source": type(source).__name__}
    if _is_streams(source):
        meta = source.metadata
        prov.update({k: meta[k] for k in ("aircraft", "trim_point") if k in meta})
    return AugmentedStreams(
        t=t,
        X=np.hstack([X, Z]),
        U=U,
        episodes=ep,
        state_names=names[0] + znames,
        input_names=names[1],
        units=base_units,
        integrated=chosen,
        C=C,
        quadrature=quadrature,
        provenance=prov,
    )


def default_augmented_q(
    n: int, q: int, x_weight: float = DEFAULT_X_WEIGHT, z_weight: float = DEFAULT_Z_WEIGHT
) -> np.ndarray:
    """Q_aug = diag(x_weight I_n, z_weight I_q): the paper's 10 I5 on x, DEFAULT_Z_WEIGHT on z."""
    return np.diag([float(x_weight)] * n + [float(z_weight)] * q)


def check_augmented_q(Q_aug: Any, state_names: Sequence[str], n: int) -> np.ndarray:
    """Q_aug of size n + q (the augmented state), giving every integral a weight."""
    k = len(state_names)
    try:
        Q = np.array(Q_aug, dtype=float)
    except (TypeError, ValueError) as exc:
        raise AftcError(f"Q_aug is not a numeric matrix: {exc}") from None
    if Q.shape != (k, k):
        raise AftcError(
            f"Q_aug must be {k}x{k} for the augmented state [{', '.join(state_names)}] "
            f"({n} states + {k - n} integral(s)), got shape {Q.shape}"
        )
    for j in range(n, k):
        if not np.any(Q[:, j]):
            raise AftcError(
                f"Q_aug gives {state_names[j]} no weight: the integrator mode (eigenvalue 0, "
                f"eigenvector e_{state_names[j]}) is undetectable; weight it (default "
                f"{DEFAULT_Z_WEIGHT:g})"
            )
    return Q


def _default_options(source: Any) -> DataOptions:
    """The learner settings of ``pipeline.learn_gain`` for Streams, else build_learning_data's."""
    if not _is_streams(source):
        return DataOptions()
    return learner_options(float(source.metadata["dt"]))


def integral_conditioning(data: LearningData, n: int) -> dict[str, float]:
    """Conditioning of the z columns of the VI regressor: full vs x-only, and z's new content.

    ``z_residual_min_sv``: smallest singular value of the (unit-norm) columns involving z
    after projection off the x-only columns: 1 = orthogonal to them, 0 = collinear.
    """
    core, tags = data.core_regressor()
    Th = core / np.where(np.linalg.norm(core, axis=0) > 0, np.linalg.norm(core, axis=0), 1.0)
    znames = {f"x_{s}" for s in data.state_names[n:]}
    zc = [i for i, tag in enumerate(tags) if znames & set(tag)]
    xc = [i for i in range(core.shape[1]) if i not in set(zc)]
    Qx = np.linalg.qr(Th[:, xc])[0]
    resid = Th[:, zc] - Qx @ (Qx.T @ Th[:, zc])
    return {
        "condition_number": float(np.linalg.cond(Th)),
        "x_only_condition_number": float(np.linalg.cond(Th[:, xc])),
        "z_residual_min_sv": float(np.linalg.svd(resid, compute_uv=False).min()),
        "learner_condition_number": float(data.condition_number),
    }


def implied_integrator(data: LearningData, C: np.ndarray) -> dict[str, float]:
    """How closely the data-implied plant shows z' = C x: max |error| of z's rows and columns."""
    A, B = implied_model(data)
    n = C.shape[1]
    return {
        "z_row_error": float(np.abs(A[n:, :n] - C).max()),
        "z_zz_block": float(np.abs(A[n:, n:]).max()),
        "z_column_max": float(np.abs(A[:n, n:]).max()),
        "z_input_max": float(np.abs(B[n:]).max()),
    }


def learn_augmented(
    source: Any,
    Q_aug: Any = None,
    R: Any = None,
    integrate: Sequence[str] = DEFAULT_INTEGRATE,
    *,
    learner: Learner | None = None,
    episodes: Any = None,
    channels: Channels | None = None,
    provenance: Mapping[str, Any] | None = None,
) -> LearnResult:
    """K_aug = R^-1 B_aug^T P_aug = [K_x, K_z] (20) for (19) on [x; z], learned from the streams.

    Parameters
    ----------
    source : Streams, DataFrame or (t, X, U)
        The logged streams (as :func:`augment_streams` takes them).
    Q_aug : array_like, optional
        (n+q)x(n+q) weight on [x; z] (default :func:`default_augmented_q`).
    R : array_like, optional
        m x m input weight (default I_m).
    integrate : sequence of str
        The states whose integrals z are (default ``("dh",)``).
    learner : Learner, optional
        Method, its start and stopping rules, and the learning data's options (default VI;
        data options ``pipeline.learn_gain``'s for Streams, else ``DataOptions()``); z uses
        their quadrature.
    episodes : array_like, optional
        One index per frame (default: the source's).
    channels : Channels, optional
        Names (and units) of a DataFrame's or tuple's columns (default: the paper's).
    provenance : mapping, optional
        Recorded in the result.

    Returns
    -------
    LearnResult
        Its ``provenance["integral_action"]`` records the integrated states, their units, C,
        the conditioning and the data-implied integrator; ``split_gain`` returns (K_x, K_z).
    """
    lrn = Learner() if learner is None else learner
    ch = Channels() if channels is None else channels
    names = _names(source, ch.state_names, ch.input_names)
    chosen = check_integrate(integrate, names[0])
    n, q, m = len(names[0]), len(chosen), len(names[1])
    aug_names = names[0] + tuple(integral_name(s) for s in chosen)
    Q = default_augmented_q(n, q) if Q_aug is None else check_augmented_q(Q_aug, aug_names, n)
    Q, R = validate_weights(Q, np.eye(m) if R is None else R, n + q, m)
    options = _default_options(source) if lrn.data is None else lrn.data
    aug = augment_streams(
        source,
        chosen,
        episodes=episodes,
        quadrature=options.quadrature,
        state_names=names[0],
        input_names=names[1],
        units=ch.units,
    )
    data = aug.learning_data(options)
    res = lrn.learn(data, Q, R, provenance=provenance)
    record = {
        **aug.record(),
        "data_options": options.changes(),
        "conditioning": integral_conditioning(data, n),
        "implied_integrator": implied_integrator(data, aug.C),
    }
    res.provenance["integral_action"] = record
    res.notes.append(
        f"integral action on {', '.join(chosen)}: K is [K_x, K_z], m x (n+q) = {m}x{n + q}"
    )
    return res


def split_gain(result: LearnResult | Any, q: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(K_x, K_z) of an augmented gain; q read from the result's integral-action record."""
    if isinstance(result, LearnResult):
        K = np.asarray(result.K, dtype=float)
        if q is None:
            rec = result.provenance.get("integral_action")
            if not isinstance(rec, Mapping) or "states" not in rec:
                raise AftcError("result records no integral action (provenance.integral_action)")
            q = len(rec["states"])
    else:
        K = np.asarray(result, dtype=float)
    if q is None or not 0 < q < K.shape[-1]:
        raise AftcError(f"split_gain needs 0 < q < {K.shape[-1]} integrals, got q = {q}")
    return K[:, :-q], K[:, -q:]


def augmented_model(
    A: Any, B: Any, integrate: Sequence[str] = DEFAULT_INTEGRATE, state_names: Any = None
) -> tuple[np.ndarray, np.ndarray]:
    """(A_aug, B_aug) = ([[A, 0], [C, 0]], [[B], [0]]): a model-based reference only."""
    A, B = check_plant(A, B)
    n, m = B.shape
    sn = _default_names(n, PAPER_STATE_NAMES, "x") if state_names is None else tuple(state_names)
    C = selection_matrix(integrate, sn)
    q = C.shape[0]
    A_aug = np.block([[A, np.zeros((n, q))], [C, np.zeros((q, q))]])
    return A_aug, np.vstack([B, np.zeros((q, m))])


def integral_action_check(
    A: Any, B: Any, integrate: Sequence[str] = DEFAULT_INTEGRATE, state_names: Any = None
) -> dict[str, Any]:
    """Stabilisability of (A_aug, B_aug): controllability rank, PBH at Re >= 0, zero at s = 0.

    Integral action needs rank [[A, B], [C, 0]] = n + q (no transmission zero at s = 0);
    detectability through Q_aug needs a weight on every integral (``check_augmented_q``).
    """
    A, B = check_plant(A, B)
    A_aug, B_aug = augmented_model(A, B, integrate, state_names)
    k, n = A_aug.shape[0], A.shape[0]
    ctrb = np.hstack([np.linalg.matrix_power(A_aug, i) @ B_aug for i in range(k)])
    pbh = {}
    for lam in np.linalg.eigvals(A_aug):
        if lam.real >= -1e-9:
            M = np.hstack([A_aug - lam * np.eye(k), B_aug])
            pbh[f"{lam.real:.4g}{lam.imag:+.4g}j"] = float(np.linalg.svd(M, compute_uv=False)[-1])
    C = A_aug[n:, :n]
    ros = np.block([[A, B], [C, np.zeros((C.shape[0], B.shape[1]))]])
    ros_sv = np.linalg.svd(ros, compute_uv=False)
    scale = float(np.linalg.norm(np.hstack([A_aug, B_aug]), 2))
    return {
        "states": k,
        "controllability_rank": int(np.linalg.matrix_rank(ctrb)),
        "pbh_min_sv": pbh,
        "stabilisable": bool(all(v > 1e-9 * scale for v in pbh.values())),
        "zero_at_origin_rank": int(np.linalg.matrix_rank(ros)),
        "zero_at_origin_min_sv": float(ros_sv[min(k, ros_sv.size) - 1]),
    }
