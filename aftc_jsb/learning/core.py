"""Off-policy learning of the paper's gain K_t = R^-1 B^T P_t (20) from logged input/state data.

Neither A nor B is used.  Along any trajectory of x' = A x + B u (+ d) and for any symmetric P,

    x(t_b)^T P x(t_b) - x(t_a)^T P x(t_a)
        = int x^T (A^T P + P A) x dt + 2 int x^T P B u dt (+ 2 int x^T P d dt),

so interval data (the "dxx", "Ixx", "Ixu", "Ix" matrices, built once) turn the Riccati
equation (19)/(21) into least-squares problems.  Two learners share the data:

* ``method="vi"`` (default): off-policy value iteration, Bian & Jiang, Automatica 71 (2016).
  No stabilising start: P_0 = 0.  The regressor is factored once; each step reads
  H_k = A^T P_k + P_k A and K_k = R^-1 B^T P_k off the data and sets
  P_{k+1} = P_k + eps_k (H_k + Q - K_k^T R K_k).
* ``method="pi"``: off-policy policy iteration, Jiang & Jiang, Automatica 48(10) (2012).
  Needs a stabilising K0 and refuses (AftcError) when the data show it is not.

VI is the default because at the glide-slope trim A has an eigenvalue at or just right of zero,
where PI from K0 = 0 lands on a wrong, non-stabilising Riccati solution (NOTES.md).

Data (``build_learning_data``): U[k] is held over [t_k, t_k+1) (zero-order hold).  Integrals are
per-frame trapezoids (x u^T as h/2 (x_k + x_k+1) u_k^T); ``quadrature="corrected"`` (default)
adds the Euler-Maclaurin O(h^2) terms (end terms by finite differences, input-jump terms, one
nuisance regressor P A B), leaving O(h^4): about 1e-8 relative gain error at 120 Hz versus
2e-5 .. 7e-5 for the plain trapezoid.  ``window="smooth"`` modulates each interval by
sin^2 instead of taking x(t_b), x(t_a): far less sensitive to measurement noise.
Affine term (default on): a constant offset (trim error in x or u) makes x' = A x + B u + d, so
d(x^T P x) gains 2 x^T P d; the n columns int x dt absorb it exactly (int u dt and int 1 dt have
zero true coefficient and are not used; no int u u^T term appears either).  ``offset`` in the
result is the estimated d.
Rank / persistence of excitation is checked once on the column-normalised regressor; a
deficiency raises AftcError naming the rank, the rank needed, the condition number and the
channels that carry the null space.

Conventions: ``svec`` coordinates of a symmetric n x n matrix are its upper-triangle entries
(row-major ``triu_indices`` order); ``phi(S)`` is the row with phi(S) . svec(P) = <S, P>
(weights 1 on the diagonal, 2 off it).  The data matrices do not depend on (Q, R): re-learning for
another weighting (e.g. the paper's R = 0.01 I after 15 s, erratum 8) needs no new flight.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
import scipy.linalg as sla

from aftc_jsb.atomic import write_json_atomic
from aftc_jsb.errors import AftcError
from aftc_jsb.paper import INPUT_NAMES, STATE_NAMES, UNITS

PAPER_STATE_NAMES = STATE_NAMES
PAPER_INPUT_NAMES = INPUT_NAMES
PAPER_UNITS = UNITS
QUADRATURES = ("corrected", "trapezoid")
WINDOWS = ("box", "smooth")
MIN_INTERVALS = 60


# --------------------------------------------------------------------------- svec helpers


def n_sym(n: int) -> int:
    """Number of svec unknowns of a symmetric n x n matrix: n(n+1)/2."""
    return n * (n + 1) // 2


@lru_cache(maxsize=32)
def _triu(n: int) -> tuple[np.ndarray, np.ndarray]:
    iu, ju = np.triu_indices(n)
    iu.flags.writeable = ju.flags.writeable = False
    return iu, ju


@lru_cache(maxsize=32)
def _phi_weights(n: int) -> np.ndarray:
    iu, ju = _triu(n)
    w = np.where(iu == ju, 1.0, 2.0)
    w.flags.writeable = False
    return w


def svec(S: np.ndarray) -> np.ndarray:
    """Upper-triangle coordinates of a symmetric matrix (the unknowns of P_t in (19))."""
    iu, ju = _triu(S.shape[-1])
    return S[..., iu, ju]


def unsvec(p: np.ndarray, n: int) -> np.ndarray:
    """Symmetric n x n matrix from its upper-triangle coordinates."""
    iu, ju = _triu(n)
    S = np.zeros((n, n))
    S[iu, ju] = p
    S[ju, iu] = p
    return S


def phi(S: np.ndarray) -> np.ndarray:
    """Rows phi(S) with phi(S) . svec(P) = <S, P> for symmetric P (S: (..., n, n))."""
    n = S.shape[-1]
    iu, ju = _triu(n)
    Ssym = 0.5 * (S + np.swapaxes(S, -1, -2))
    return Ssym[..., iu, ju] * _phi_weights(n)


# --------------------------------------------------------------------------- validation


def _finite_rows(name: str, a: np.ndarray) -> None:
    bad = ~np.isfinite(a)
    if bad.ndim > 1:
        bad = bad.any(axis=tuple(range(1, bad.ndim)))
    if bad.any():
        idx = np.flatnonzero(bad)
        raise AftcError(
            f"{name} has NaN/inf at row {idx[0]} ({idx.size} bad row(s)); clean the streams first"
        )


def validate_weights(Q: Any, R: Any, n: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Check the LQ weights of (19): Q symmetric PSD n x n, R symmetric PD m x m."""
    out = []
    for name, W, k in (("Q", Q, n), ("R", R, m)):
        try:
            W = np.array(W, dtype=float)
        except (TypeError, ValueError) as exc:
            raise AftcError(f"{name} is not a numeric matrix: {exc}") from None
        if W.ndim == 0 or W.ndim == 1 and W.size == k:
            W = np.diag(np.broadcast_to(W, (k,)).astype(float))
        if W.shape != (k, k):
            raise AftcError(f"{name} must be {k}x{k} to match the data, got shape {W.shape}")
        if not np.isfinite(W).all():
            raise AftcError(f"{name} has NaN/inf entries")
        scale = max(float(np.abs(W).max()), 1e-300)
        if np.abs(W - W.T).max() > 1e-10 * scale:
            raise AftcError(
                f"{name} must be symmetric (max |{name} - {name}^T| = {np.abs(W - W.T).max():.3g})"
            )
        W = 0.5 * (W + W.T)
        lam = float(np.linalg.eigvalsh(W).min())
        if name == "Q" and lam < -1e-12 * scale:
            raise AftcError(f"Q must be positive semidefinite (smallest eigenvalue {lam:.3g})")
        if name == "R" and lam <= 1e-12 * scale:
            raise AftcError(f"R must be positive definite (smallest eigenvalue {lam:.3g})")
        out.append(W)
    return out[0], out[1]


def _default_names(k: int, paper: tuple[str, ...], prefix: str) -> tuple[str, ...]:
    return paper if k == len(paper) else tuple(f"{prefix}{i + 1}" for i in range(k))


def _check_names(
    kind: str, names: Sequence[str] | None, k: int, paper: tuple[str, ...], prefix: str
) -> tuple[str, ...]:
    if names is None:
        return _default_names(k, paper, prefix)
    names = tuple(str(s) for s in names)
    if len(names) != k:
        raise AftcError(f"{kind} names {list(names)} do not match the {k} data columns")
    if len(set(names)) != k:
        raise AftcError(f"{kind} names must be distinct, got {list(names)}")
    return names


def default_units(state_names: Sequence[str], input_names: Sequence[str]) -> dict[str, str]:
    """Units of the paper's names (erratum 9: m/s, deg, deg/s, deg, m; deg, deg, %); else {}."""
    return {s: PAPER_UNITS[s] for s in (*state_names, *input_names) if s in PAPER_UNITS}


# --------------------------------------------------------------------------- streams


def streams_arrays(
    df: Any, state_names: Sequence[str], input_names: Sequence[str]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Extract (t, X, U) from a streams DataFrame with columns t, x_<state>, u_<input>."""
    cols = ["t"] + [f"x_{s}" for s in state_names] + [f"u_{s}" for s in input_names]
    missing = [c for c in cols if c not in df.columns]
    if missing:
        raise AftcError(f"streams lack column(s) {', '.join(missing)}")
    try:
        data = df[cols].to_numpy(dtype=float)
    except (TypeError, ValueError) as exc:
        raise AftcError(f"streams columns are not numeric: {exc}") from None
    bad = ~np.isfinite(data).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        which = [c for c, ok in zip(cols, np.isfinite(data[i]), strict=True) if not ok]
        raise AftcError(
            f"streams row {i} (index {df.index[i]!r}) has NaN/inf in "
            f"{', '.join(which)} ({int(bad.sum())} bad row(s))"
        )
    n = len(state_names)
    return data[:, 0].copy(), data[:, 1 : 1 + n].copy(), data[:, 1 + n :].copy()


# --------------------------------------------------------------------------- data matrices


@dataclass(eq=False)
class LearningData:
    """Interval data matrices (Q, R independent) and the once-factored VI regressor."""

    n: int
    m: int
    dxx: np.ndarray  # (N, s): phi(x_b x_b^T - x_a x_a^T) [+ end correction]
    ixx: np.ndarray  # (N, n, n): int x x^T dt
    ixu: np.ndarray  # (N, n, m): int x u^T dt [+ held-input correction]
    ix: np.ndarray | None  # (N, n): int x dt (affine term), None when off
    iw: np.ndarray | None  # (N, n, m): jump regressor of the corrected quadrature, or None
    lengths: np.ndarray  # (N,) interval lengths in s
    dt: float
    interval_frames: int
    quadrature: str
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    units: dict[str, str]
    provenance: dict[str, Any]
    rank_rtol: float = 1e-8
    notes: list[str] = field(default_factory=list)
    channel_rms: dict[str, float] = field(default_factory=dict)
    window: str = "box"
    # filled by _factor():
    G: np.ndarray = field(init=False, repr=False)  # (p, s): svec(P) -> unknowns
    EtE: np.ndarray = field(init=False, repr=False)  # residual quadratic form
    DtD: np.ndarray = field(init=False, repr=False)
    rank: int = field(init=False)
    rank_needed: int = field(init=False)
    condition_number: float = field(init=False)

    def __post_init__(self) -> None:
        self._factor()

    @property
    def n_intervals(self) -> int:
        """Number of interval rows of the regressor."""
        return int(self.dxx.shape[0])

    @property
    def interval_s(self) -> float:
        """Mean interval length in seconds."""
        return float(self.lengths.mean())

    @property
    def affine(self) -> bool:
        """Whether the constant-offset (affine) regressor int x dt is in the fit."""
        return self.ix is not None

    def core_regressor(self) -> tuple[np.ndarray, list[tuple[str, ...]]]:
        """VI regressor [phi(Ixx), 2 Ixu, 2 Ix] with a channel tag for each column."""
        N, n, m = self.n_intervals, self.n, self.m
        iu, ju = _triu(n)
        blocks = [phi(self.ixx), 2.0 * np.swapaxes(self.ixu, 1, 2).reshape(N, m * n)]
        sn, un = self.state_names, self.input_names
        tags: list[tuple[str, ...]] = [
            (f"x_{sn[i]}", f"x_{sn[j]}") for i, j in zip(iu, ju, strict=True)
        ]
        tags += [(f"u_{un[a]}", f"x_{sn[i]}") for a in range(m) for i in range(n)]
        if self.ix is not None:
            blocks.append(2.0 * self.ix)
            tags += [(f"x_{s}",) for s in sn]
        return np.hstack(blocks), tags

    def _factor(self) -> None:
        core, tags = self.core_regressor()
        full = core
        if self.iw is not None:
            W = 2.0 * np.swapaxes(self.iw, 1, 2).reshape(self.n_intervals, self.m * self.n)
            full = np.hstack([core, W])
        info = _svd_info(full, self.rank_rtol)
        if info["rank"] < full.shape[1] and full is not core:
            info = _svd_info(core, self.rank_rtol)
            if info["rank"] == core.shape[1]:
                self.notes.append("held-input jump regressor not excited: jump term dropped")
                self.iw, full = None, core
        self.rank, self.condition_number = info["rank"], info["cond"]
        self.rank_needed = core.shape[1] if info["rank"] < full.shape[1] else full.shape[1]
        if self.rank < self.rank_needed:
            raise AftcError(self._deficiency_message(info, tags))
        Uf, sv, Vt, scale = info["U"], info["sv"], info["Vt"], info["scale"]
        D = self.dxx
        self.G = (Vt.T @ ((Uf.T @ D) / sv[:, None])) / scale[:, None]
        E = D - full @ self.G
        self.EtE = E.T @ E
        self.DtD = D.T @ D

    def _deficiency_message(self, info: dict[str, Any], tags: list[tuple[str, ...]]) -> str:
        V = info["Vt"][self.rank :].T
        weight: dict[str, float] = {}
        for c, tag in enumerate(tags):
            w = float((V[c] ** 2).sum()) / max(V.shape[1], 1)
            for ch in set(tag):
                weight[ch] = weight.get(ch, 0.0) + w
        ranked = sorted(weight.items(), key=lambda kv: -kv[1])
        top = [f"{ch} ({w:.2f})" for ch, w in ranked if w >= 0.4] or [
            f"{ranked[0][0]} ({ranked[0][1]:.2f})"
        ]
        parts = f"{n_sym(self.n)} P + {self.m * self.n} K"
        if self.ix is not None:
            parts += f" + {self.n} affine"
        rms = ", ".join(f"{k}={v:.3g}" for k, v in self.channel_rms.items())
        return (
            f"data not persistently exciting: regressor rank {self.rank} < {self.rank_needed}"
            f" needed ({parts}), condition number {info['cond']:.3g}; unexcited-looking "
            f"channel(s) (null-space weight): {', '.join(top)}; rms {rms or '?'}"
        )


def _svd_info(Theta: np.ndarray, rtol: float) -> dict[str, Any]:
    """Thin SVD of the column-normalised regressor: rank, condition number, factors."""
    scale = np.linalg.norm(Theta, axis=0)
    scale[scale == 0] = 1.0
    Uf, sv, Vt = np.linalg.svd(Theta / scale, full_matrices=False)
    rank = int((sv > rtol * sv[0]).sum()) if sv[0] > 0 else 0
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    return {"rank": rank, "cond": cond, "U": Uf, "sv": sv, "Vt": Vt, "scale": scale}


def _windows(
    n_frames: int, interval_frames: int | None, stride_frames: int | None, p: int
) -> tuple[int, np.ndarray, np.ndarray]:
    """Interval start/end frame indices; frames 0 and n_frames-1 are kept as neighbours."""
    usable = n_frames - 2
    if interval_frames is None:
        interval_frames = max(1, usable // max(MIN_INTERVALS, 2 * p))
    for name, v in (("interval_frames", interval_frames), ("stride_frames", stride_frames)):
        if v is not None and (not isinstance(v, int | np.integer) or isinstance(v, bool) or v < 1):
            raise AftcError(f"{name} must be a positive integer, got {v!r}")
    L = int(interval_frames)
    stride = L if stride_frames is None else int(stride_frames)
    n_rows = (usable - L) // stride + 1 if usable >= L else 0
    if n_rows < p + 1:
        raise AftcError(
            f"{n_frames} frames give {n_rows} intervals of {L} frames, need > {p} "
            "(the unknown count): use longer streams or shorter intervals"
        )
    a = 1 + stride * np.arange(n_rows)
    return L, a, a + L


def _cum(f: np.ndarray) -> np.ndarray:
    return np.concatenate([np.zeros((1,) + f.shape[1:]), np.cumsum(f, axis=0)])


def _frame_sums(f: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sum per-frame quantities f[k] (frame k = [t_k, t_k+1)) over frames a..b-1."""
    c = _cum(f)
    return c[b] - c[a]


def _node_sums(f: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Trapezoid-weighted node sums: f[a]/2 + f[a+1] + ... + f[b-1] + f[b]/2."""
    c = _cum(f)
    return c[b + 1] - c[a] - 0.5 * (f[a] + f[b])


def _outer(x: np.ndarray, y: np.ndarray | None = None) -> np.ndarray:
    return x[:, :, None] * (x if y is None else y)[:, None, :]


def build_learning_data(
    t: Any,
    X: np.ndarray | None = None,
    U: np.ndarray | None = None,
    *,
    interval_frames: int | None = None,
    stride_frames: int | None = None,
    affine: bool = True,
    quadrature: str = "corrected",
    window: str = "box",
    state_names: Sequence[str] | None = None,
    input_names: Sequence[str] | None = None,
    units: Mapping[str, str] | None = None,
    provenance: Mapping[str, Any] | None = None,
    rank_rtol: float = 1e-8,
) -> LearningData:
    """Build dxx, Ixx, Ixu (and Ix) once from streams (arrays or a DataFrame) for (19)-(21).

    ``U[k]`` is held over [t_k, t_k+1).  Intervals are ``interval_frames`` long (default: at
    least 60 intervals and twice the unknown count) and start every ``stride_frames`` frames
    (default: back to back; smaller strides overlap the intervals, which averages endpoint noise).
    ``quadrature="trapezoid"``: trapezoid for x x^T, h/2 (x_k + x_k+1) u_k^T for x u^T (error
    O(h^2)).  ``"corrected"`` (default) also removes the O(h^2) term, see ``_corrections``.
    ``window="box"`` (default): sharp intervals, dxx from the end samples (Jiang & Jiang);
    ``"smooth"``: sin^2-modulated windows (default twice as long, overlapping by 3/4), 10-30x
    less sensitive to measurement noise; with noisy streams prefer ``quadrature="trapezoid"``
    there (the corrected quadrature's nuisance regressor then fits noise).
    """
    if not isinstance(t, np.ndarray) and hasattr(t, "columns"):
        state_names = tuple(state_names or PAPER_STATE_NAMES)
        input_names = tuple(input_names or PAPER_INPUT_NAMES)
        provenance = {"source": "DataFrame", **dict(provenance or {})}
        t, X, U = streams_arrays(t, state_names, input_names)
    if X is None or U is None:
        raise AftcError("build_learning_data needs t, X, U arrays or a streams DataFrame")
    t, X, U = (np.asarray(v, dtype=float) for v in (t, X, U))
    if t.ndim != 1 or X.ndim != 2 or U.ndim != 2:
        raise AftcError(
            f"need t (N,), X (N,n), U (N,m); got shapes {t.shape}, {X.shape}, {U.shape}"
        )
    if not (t.size == X.shape[0] == U.shape[0]):
        raise AftcError(f"t, X, U lengths differ: {t.size}, {X.shape[0]}, {U.shape[0]}")
    for name, v in (("t", t), ("X", X), ("U", U)):
        _finite_rows(name, v)
    h = np.diff(t)
    if (h <= 0).any():
        raise AftcError(f"t must increase strictly (row {int(np.flatnonzero(h <= 0)[0]) + 1})")
    if quadrature not in QUADRATURES:
        raise AftcError(f"quadrature must be one of {QUADRATURES}, got {quadrature!r}")
    if window not in WINDOWS:
        raise AftcError(f"window must be one of {WINDOWS}, got {window!r}")
    n, m = X.shape[1], U.shape[1]
    state_names = _check_names("state", state_names, n, PAPER_STATE_NAMES, "x")
    input_names = _check_names("input", input_names, m, PAPER_INPUT_NAMES, "u")
    p = n_sym(n) + m * n + (n if affine else 0)
    if window == "smooth" and interval_frames is None:
        interval_frames = 2 * max(1, (t.size - 2) // max(MIN_INTERVALS, 2 * p))
    if window == "smooth" and stride_frames is None and interval_frames is not None:
        stride_frames = max(1, int(interval_frames) // 4)
    L, a, b = _windows(t.size, interval_frames, stride_frames, p)
    notes: list[str] = []
    dt = float(np.median(h))
    if np.abs(h - dt).max() > 1e-6 * dt:
        if window == "smooth":
            raise AftcError("window='smooth' needs uniform frames (t has varying steps)")
        if quadrature == "corrected":
            notes.append("frames not uniform: corrected quadrature replaced by trapezoid")
            quadrature = "trapezoid"
    XX = _outer(X)
    if window == "smooth":
        dxx, ixx, ixu, ix, iw = _smooth_rows(X, U, XX, dt, L, a, quadrature)
        ix = ix if affine else None
    else:
        dxx, ixx, ixu, ix, iw = _box_rows(X, U, XX, h, dt, a, b, affine, quadrature)
    rms = np.sqrt(np.mean(np.hstack([X, U]) ** 2, axis=0))
    names = [f"x_{s}" for s in state_names] + [f"u_{s}" for s in input_names]
    return LearningData(
        n=n,
        m=m,
        dxx=dxx,
        ixx=ixx,
        ixu=ixu,
        ix=ix,
        iw=iw,
        lengths=t[b] - t[a],
        dt=dt,
        interval_frames=L,
        quadrature=quadrature,
        state_names=state_names,
        input_names=input_names,
        units=dict(units) if units is not None else default_units(state_names, input_names),
        provenance=dict(provenance or {}),
        rank_rtol=rank_rtol,
        notes=notes,
        channel_rms={k: float(v) for k, v in zip(names, rms, strict=True)},
        window=window,
    )


def _box_rows(
    X: np.ndarray,
    U: np.ndarray,
    XX: np.ndarray,
    h: np.ndarray,
    dt: float,
    a: np.ndarray,
    b: np.ndarray,
    affine: bool,
    quadrature: str,
) -> tuple[np.ndarray, ...]:
    """Interval rows with sharp ends: dxx from x(t_b), x(t_a), integrals by frame quadrature."""
    xs = 0.5 * h[:, None] * (X[:-1] + X[1:])
    ixx = _frame_sums(0.5 * h[:, None, None] * (XX[:-1] + XX[1:]), a, b)
    ixu = _frame_sums(_outer(xs, U[:-1]), a, b)
    ix = _frame_sums(xs, a, b) if affine else None
    dxx = phi(XX[b] - XX[a])
    iw = None
    if quadrature == "corrected":
        dxx, ixu, iw = _corrections(X, U, XX, dt, a, b, dxx, ixu)
    return dxx, ixx, ixu, ix, iw


def _smooth_rows(
    X: np.ndarray, U: np.ndarray, XX: np.ndarray, h: float, L: int, a: np.ndarray, quadrature: str
) -> tuple[np.ndarray, ...]:
    """Modulated rows: int w d(x^T P x) = -int w' x^T P x, w = sin^2(pi tau) zero at both ends.

    Endpoint noise is averaged over the window instead of entering through two samples.  The
    trapezoid error (h^2/12) sum [(w V')']_frame has, for this w, only node jumps:
    -2 w'_j x_j^T P B du_j - 4 w_j c_j^T P B du_j - 2 w_j x_j^T (P A B) du_j, and the left side
    -int w' V has the end term (h^2/12) w''(ends) (V_b - V_a); ``"corrected"`` removes them.
    """
    tau = np.arange(L + 1) / L
    T = L * h
    w = np.sin(np.pi * tau) ** 2
    dw = (np.pi / T) * np.sin(2.0 * np.pi * tau)  # w'(t)
    ubar = np.zeros_like(U)
    ubar[1:] = 0.5 * (U[1:] + U[:-1])
    stride = int(a[1] - a[0]) if a.size > 1 else 1
    first = int(a[0])

    def wsum(f: np.ndarray, wts: np.ndarray) -> np.ndarray:
        view = np.lib.stride_tricks.sliding_window_view(f, L + 1, axis=0)
        view = view[first::stride][: a.size]
        return np.tensordot(view, wts, axes=([-1], [0]))

    ixx = wsum(XX, h * w)
    dxx = -phi(wsum(XX, h * dw))
    ixu = wsum(_outer(X, ubar), h * w)
    ix = wsum(X, h * w)
    iw = None
    if quadrature == "corrected":
        k2 = h * h / 12.0
        b = a + L
        dxx = dxx + k2 * (2.0 * np.pi**2 / T**2) * phi(XX[b] - XX[a])
        du = np.zeros_like(U)
        du[1:] = U[1:] - U[:-1]
        c = np.zeros_like(X)
        c[1:-1] = (X[2:] - X[:-2]) / (2.0 * h)
        ixu = ixu + 2.0 * k2 * (wsum(_outer(X, du), dw) + wsum(_outer(c, du), w))
        iw = k2 * wsum(_outer(X, du), w)
    return dxx, ixx, ixu, ix, iw


def _corrections(
    X: np.ndarray,
    U: np.ndarray,
    XX: np.ndarray,
    h: float,
    a: np.ndarray,
    b: np.ndarray,
    dxx: np.ndarray,
    ixu: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Remove the O(h^2) per-frame trapezoid error (Euler-Maclaurin with held inputs).

    Per frame, trapezoid - exact = h^2/12 [V'']_frame with V = x^T P x.  Summed over an interval
    [a, b] this is the end difference [V'']_a^b, estimated from second differences of x x^T less
    the 2 x^T P B u' they contain, plus the jumps of V'' where u steps by du_j:
    -4 c_j^T P B du_j - 2 x_j^T (P A B) du_j, c_j the central difference of x (interior nodes
    in full, the two end nodes by half).  Terms in P go to dxx, in P B to Ixu; P A B is a nuisance
    unknown with regressor Iw.  What is left is O(h^4) per unit time.
    """
    k2 = h * h / 12.0
    d2a = (XX[a + 1] - 2.0 * XX[a] + XX[a - 1]) / (h * h)
    d2b = (XX[b + 1] - 2.0 * XX[b] + XX[b - 1]) / (h * h)
    dxx = dxx + k2 * phi(d2b - d2a)
    du = np.zeros_like(U)
    du[1:] = U[1:] - U[:-1]  # du[j] = u_j - u_j-1
    c = np.zeros_like(X)
    c[1:-1] = (X[2:] - X[:-2]) / (2.0 * h)
    end = (_outer(X[b], du[b]) - _outer(X[a], du[a])) / h
    ixu = ixu + k2 * (end + 2.0 * _node_sums(_outer(c, du), a, b))
    return dxx, ixu, k2 * _node_sums(_outer(X, du), a, b)


def learning_data_from_integrals(
    x_start: np.ndarray,
    x_end: np.ndarray,
    ixx: np.ndarray,
    ixu: np.ndarray,
    ix: np.ndarray | None,
    lengths: np.ndarray,
    *,
    dt: float = 0.0,
    state_names: Sequence[str] | None = None,
    input_names: Sequence[str] | None = None,
    units: Mapping[str, str] | None = None,
    provenance: Mapping[str, Any] | None = None,
    rank_rtol: float = 1e-8,
) -> LearningData:
    """LearningData from interval end states and (e.g. exact) integrals; ix=None: no affine."""
    x_start, x_end = np.asarray(x_start, float), np.asarray(x_end, float)
    ixx, ixu = np.asarray(ixx, float), np.asarray(ixu, float)
    N, n = x_start.shape
    m = ixu.shape[2]
    if x_end.shape != (N, n) or ixx.shape != (N, n, n) or ixu.shape != (N, n, m):
        raise AftcError("integral arrays do not have matching (N, n, m) shapes")
    for name, a in (("x_start", x_start), ("x_end", x_end), ("ixx", ixx), ("ixu", ixu)):
        _finite_rows(name, a)
    sn = _check_names("state", state_names, n, PAPER_STATE_NAMES, "x")
    un = _check_names("input", input_names, m, PAPER_INPUT_NAMES, "u")
    dxx = phi(x_end[:, :, None] * x_end[:, None, :] - x_start[:, :, None] * x_start[:, None, :])
    lengths = np.asarray(lengths, float)
    return LearningData(
        n=n,
        m=m,
        dxx=dxx,
        ixx=ixx,
        ixu=ixu,
        ix=None if ix is None else np.asarray(ix, float),
        iw=None,
        lengths=lengths,
        dt=dt,
        interval_frames=0,
        quadrature="given",
        state_names=sn,
        input_names=un,
        units=dict(units) if units is not None else default_units(sn, un),
        provenance=dict(provenance or {}),
        rank_rtol=rank_rtol,
    )


# --------------------------------------------------------------------------- result


_ARRAY_FIELDS = ("K", "P", "Q", "R", "offset")


@dataclass(eq=False)
class LearnResult:
    """Learned gain K_t = R^-1 B^T P_t (20) with P_t solving (19)/(21), plus diagnostics."""

    K: np.ndarray
    P: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    method: str
    iterations: int
    converged: bool
    residuals: list[float]
    condition_number: float
    rank: int
    rank_needed: int
    n_intervals: int
    interval_s: float
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    units: dict[str, str]
    provenance: dict[str, Any]
    history: list[float]
    affine: bool = True
    quadrature: str = "corrected"
    window: str = "box"
    offset: np.ndarray | None = None
    closed_loop_max_real: float = math.nan
    elapsed_s: float = 0.0
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dict (arrays as nested lists, non-finite floats as None)."""
        out: dict[str, Any] = {}
        for f in self.__dataclass_fields__:
            v = getattr(self, f)
            if isinstance(v, np.ndarray):
                v = v.tolist()
            elif isinstance(v, tuple):
                v = list(v)
            elif isinstance(v, float) and not math.isfinite(v):
                v = None
            out[f] = v
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> LearnResult:
        """Inverse of to_dict(); AftcError on missing or malformed fields."""
        missing = [f for f in ("K", "P", "Q", "R", "method") if f not in d]
        if missing:
            raise AftcError(f"LearnResult dict lacks {', '.join(missing)}")
        kwargs: dict[str, Any] = {}
        for f, spec in cls.__dataclass_fields__.items():
            if f not in d:
                continue
            v = d[f]
            if f in _ARRAY_FIELDS and v is not None:
                v = np.array(v, dtype=float)
            elif f in ("state_names", "input_names"):
                v = tuple(v)
            elif v is None and spec.type in ("float", float):
                v = math.nan
            kwargs[f] = v
        try:
            return cls(**kwargs)
        except (TypeError, ValueError) as exc:
            raise AftcError(f"LearnResult dict is malformed: {exc}") from None

    def save_json(self, path: str | os.PathLike[str]) -> None:
        """Write JSON atomically (temp file in the same directory, then os.replace)."""
        write_json_atomic(path, self.to_dict())


def load_json(path: str | os.PathLike[str]) -> LearnResult:
    """Read a LearnResult written by LearnResult.save_json."""
    try:
        with open(path, encoding="utf-8") as fh:
            d = json.load(fh)
    except OSError as exc:
        raise AftcError(f"cannot read {os.fspath(path)}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise AftcError(f"{os.fspath(path)} is not JSON: {exc}") from None
    if not isinstance(d, dict):
        raise AftcError(f"{os.fspath(path)} does not hold a LearnResult object")
    return LearnResult.from_dict(d)


# --------------------------------------------------------------------------- helpers


def relative_gain_error(K: np.ndarray, K_ref: np.ndarray) -> float:
    """||K - K_ref||_F / ||K_ref||_F."""
    K, K_ref = np.asarray(K, float), np.asarray(K_ref, float)
    if K.shape != K_ref.shape:
        raise AftcError(f"gain shapes differ: {K.shape} vs {K_ref.shape}")
    return float(np.linalg.norm(K - K_ref) / np.linalg.norm(K_ref))


def model_based_gain(A: Any, B: Any, Q: Any, R: Any) -> tuple[np.ndarray, np.ndarray]:
    """K_t = R^-1 B^T P_t (20) with P_t from the Riccati equation (19) (scipy CARE): (K, P)."""
    A, B = np.asarray(A, float), np.asarray(B, float)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or B.ndim != 2 or B.shape[0] != A.shape[0]:
        raise AftcError(f"A must be n x n and B n x m, got {A.shape} and {B.shape}")
    Q, R = validate_weights(Q, R, A.shape[0], B.shape[1])
    try:
        P = sla.solve_continuous_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise AftcError(f"Riccati equation (19) has no stabilising solution: {exc}") from None
    return np.linalg.solve(R, B.T @ P), P


def implied_model(data: LearningData) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) implied by the factored data map P -> (A^T P + P A, B^T P); a diagnostic only."""
    n, m, s = data.n, data.m, n_sym(data.n)
    GH, GM = data.G[:s], data.G[s : s + m * n]
    B = (GM @ svec(np.eye(n))).reshape(m, n).T
    A = np.zeros((n, n))
    for j in range(n):
        E = np.zeros((n, n))
        E[j, j] = 1.0
        H = unsvec(GH @ svec(E), n)
        A[j] = H[:, j]
        A[j, j] = 0.5 * H[j, j]
    return A, B


def _closed_loop_max_real(data: LearningData, K: np.ndarray) -> float:
    A, B = implied_model(data)
    return float(np.linalg.eigvals(A - B @ K).real.max())


# --------------------------------------------------------------------------- value iteration


def _lyap_jacobian(GH: np.ndarray, GM: np.ndarray, K: np.ndarray, n: int) -> np.ndarray:
    """svec Jacobian of P -> H(P) + Q - P B R^-1 B^T P at K = R^-1 B^T P (closed-loop Lyapunov)."""
    s, m = n_sym(n), K.shape[0]
    iu, ju = _triu(n)
    T = np.zeros((s, m, n))
    r = np.arange(s)
    T[r, :, ju] += K[:, iu].T
    T[r, :, iu] += K[:, ju].T
    return GH - T.reshape(s, m * n) @ GM


def _euler_step_bound(J: np.ndarray, floor: float = 0.5) -> tuple[float, float]:
    """Explicit-Euler step for J's spectrum mu_i: min_i max(2 zeta_i, floor) / |mu_i|.

    For a mode damped by zeta_i >= floor/2 this is the Euler stability limit 2 zeta_i / |mu_i|;
    lightly damped or unstable modes get the accuracy limit floor / |mu_i| (they are nearly
    neutral along the exact flow too).  Also returns min |mu_i| (scale of the error estimate).
    """
    mu = np.linalg.eigvals(J)
    a = np.abs(mu)
    nz = a > 0
    if not nz.any():
        return 1.0, 0.0
    zeta = np.maximum(-mu.real[nz] / a[nz], 0.0)
    return float(np.min(np.maximum(2.0 * zeta, floor) / a[nz])), float(a.min())


def _vi(
    data: LearningData,
    Q: np.ndarray,
    R: np.ndarray,
    P0: np.ndarray,
    tol: float,
    max_iter: int,
    safety: float,
    decay_k0: float,
    decay_alpha: float,
    p_bound: float | None,
    refresh: int,
) -> dict[str, Any]:
    n, m, s = data.n, data.m, n_sym(data.n)
    G2 = data.G[: s + m * n]
    GH, GM = G2[:s], G2[s:]
    Rinv = np.linalg.inv(R)
    iu, ju = _triu(n)
    flat = iu * n + ju
    w = _phi_weights(n)
    qv = svec(Q)
    p0 = svec(P0)
    p = p0.copy()
    bound = p_bound if p_bound is not None else 1e8 * (1.0 + float(np.linalg.norm(Q)))
    hist = np.empty((max_iter + 1, s))
    hist[0] = p
    eps_hist = np.empty(max_iter)
    resets = refreshes = 0
    theta = safety
    eps_base = scale = 0.0
    next_refresh = 0
    fprev = math.inf
    converged = False
    sqrt = math.sqrt
    k = 0
    while k < max_iter:
        g = G2 @ p
        Mk = g[s:].reshape(m, n)
        Kk = Rinv @ Mk
        f = g[:s] + qv - (Mk.T @ Kk).ravel()[flat]
        fn = sqrt(f @ (w * f))
        if k >= next_refresh or fn > fprev:
            eps_base, scale = _euler_step_bound(_lyap_jacobian(GH, GM, Kk, n))
            next_refresh = k + refresh
            refreshes += 1
            pn = sqrt(p @ (w * p))
            if not math.isfinite(pn) or pn > bound:
                resets += 1
                if resets > 6:
                    raise AftcError(
                        f"value iteration left the bounded set {resets} times "
                        f"(|P| > {bound:.3g}): the data do not define a "
                        "stabilisable LQ problem"
                    )
                p, theta, bound = p0.copy(), 0.5 * theta, 10.0 * bound
                next_refresh, fprev = k, math.inf
                hist[k] = p
                continue
        fprev = fn
        if k > 0 and fn <= tol * scale * sqrt(p @ (w * p)):
            converged = True
            break
        eps = theta * eps_base * (1.0 + k / decay_k0) ** (-decay_alpha)
        eps_hist[k] = eps
        p = p + eps * f
        k += 1
        hist[k] = p
    return {
        "p": p,
        "hist": hist[: k + 1],
        "iterations": k,
        "converged": converged,
        "resets": resets,
        "refreshes": refreshes,
        "eps": eps_hist[:k],
    }


# --------------------------------------------------------------------------- policy iteration


def _pi_regressor(
    data: LearningData, K: np.ndarray, R: np.ndarray, Q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Jiang & Jiang (2012) rows: [dxx, -2 (Ixu + Ixx K^T) R, -2 Ix, -2 Iw] theta = -<Ixx, Q_k>."""
    N, n, m = data.n_intervals, data.n, data.m
    Z = data.ixu + data.ixx @ K.T  # (N, n, m)
    blocks = [data.dxx, -2.0 * np.swapaxes(Z @ R, 1, 2).reshape(N, m * n)]
    if data.ix is not None:
        blocks.append(-2.0 * data.ix)
    if data.iw is not None:
        blocks.append(-2.0 * np.swapaxes(data.iw, 1, 2).reshape(N, m * n))
    Qk = Q + K.T @ R @ K
    return np.hstack(blocks), -(phi(data.ixx) @ svec(Qk))


def _pi(
    data: LearningData,
    Q: np.ndarray,
    R: np.ndarray,
    K0: np.ndarray,
    tol: float,
    max_iter: int,
    mono_rtol: float,
) -> dict[str, Any]:
    n, m, s = data.n, data.m, n_sym(data.n)
    K = K0.copy()
    P_prev: np.ndarray | None = None
    hist: list[float] = []
    res: list[float] = []
    converged = False
    P = np.zeros((n, n))
    theta = np.zeros(0)
    k = 0
    for k in range(1, max_iter + 1):
        Theta, b = _pi_regressor(data, K, R, Q)
        scale = np.linalg.norm(Theta, axis=0)
        scale[scale == 0] = 1.0
        sol, _, rank, sv = np.linalg.lstsq(Theta / scale, b, rcond=data.rank_rtol)
        if rank < Theta.shape[1]:
            raise AftcError(
                f"policy iteration step {k}: regressor rank {rank} < {Theta.shape[1]} although "
                f"the data are exciting (rank {data.rank}): A - B K_{k - 1} has eigenvalues "
                "summing to zero, so K_0 is not stabilising; use method='vi'"
            )
        theta = sol / scale
        res.append(float(np.linalg.norm(Theta @ theta - b) / max(np.linalg.norm(b), 1e-300)))
        P = unsvec(theta[:s], n)
        lam = np.linalg.eigvalsh(P)
        if lam[0] <= 1e-9 * abs(lam[-1]):
            raise AftcError(
                f"policy iteration step {k}: P_{k - 1} is not positive definite (eigenvalues "
                f"{lam[0]:.3g} .. {lam[-1]:.3g}): K_{k - 1} does not stabilise the plant "
                "(K_0 not stabilising); use method='vi'"
            )
        if P_prev is not None:
            dP = P - P_prev
            hist.append(float(np.linalg.norm(dP)))
            worst = float(np.linalg.eigvalsh(-dP)[0])
            allowed = max(mono_rtol, 10.0 * res[-1]) * float(np.linalg.norm(P))
            if worst < -allowed:
                raise AftcError(
                    f"policy iteration step {k}: P_k grew (P_k-1 - P_k has eigenvalue "
                    f"{worst:.3g} < -{allowed:.3g}): iteration not monotone, K_0 not "
                    "stabilising or data inconsistent; use method='vi'"
                )
            if hist[-1] <= tol * float(np.linalg.norm(P)):
                converged = True
        K = theta[s : s + m * n].reshape(m, n)
        if converged:
            break
        P_prev = P
    return {
        "P": P,
        "K": K,
        "theta": theta,
        "iterations": k,
        "converged": converged,
        "history": hist,
        "residuals": res,
    }


# --------------------------------------------------------------------------- public entry


def learn(
    data: LearningData,
    Q: Any,
    R: Any,
    method: str = "vi",
    K0: Any = None,
    *,
    P0: Any = None,
    tol: float | None = None,
    max_iter: int | None = None,
    safety: float = 0.9,
    decay_k0: float = 2000.0,
    decay_alpha: float = 0.51,
    p_bound: float | None = None,
    refresh: int = 10,
    mono_rtol: float = 1e-4,
    provenance: Mapping[str, Any] | None = None,
) -> LearnResult:
    """Learn K_t = R^-1 B^T P_t (20), P_t the stabilising solution of (19)/(21), from data.

    VI (default): P_{k+1} = P_k + eps_k (H_k + Q - K_k^T R K_k) from P0 (default 0), with
    eps_k = safety * e(P_k) * (1 + k/decay_k0)^-decay_alpha, where e(P_k) is the largest stable
    explicit-Euler step for the spectrum of the data-based Jacobian (refreshed every ``refresh``
    steps or when the Riccati residual grows); the decay factor keeps Bian & Jiang's conditions
    sum eps_k = inf, sum eps_k^2 < inf.  Leaving the bounded set |P| <= p_bound resets P to P0
    (Bian & Jiang) and halves the safety factor.  Stops when the estimated error
    |F_k| / min|eig J_k| <= tol |P_k| (tol default 1e-11), F_k the data-based Riccati residual.
    PI: Jiang & Jiang from the stabilising K0; raises AftcError when P_k is not positive
    definite, the regressor loses rank, or P_k is not monotone (K0 not stabilising).
    """
    t0 = time.perf_counter()
    if not isinstance(data, LearningData):
        raise AftcError("learn() needs LearningData from build_learning_data()")
    n, m = data.n, data.m
    Q, R = validate_weights(Q, R, n, m)
    s, mn = n_sym(n), m * n
    notes = list(data.notes)
    if method == "vi":
        if K0 is not None:
            notes.append("K0 ignored by value iteration")
        P0 = np.zeros((n, n)) if P0 is None else _check_P0(P0, n)
        out = _vi(
            data,
            Q,
            R,
            P0,
            1e-11 if tol is None else tol,
            20000 if max_iter is None else max_iter,
            safety,
            decay_k0,
            decay_alpha,
            p_bound,
            refresh,
        )
        p = out["p"]
        P = unsvec(p, n)
        theta = data.G @ p
        K = np.linalg.solve(R, theta[s : s + mn].reshape(m, n))
        hist = out["hist"]
        w = _phi_weights(n)
        steps = np.sqrt(((np.diff(hist, axis=0) ** 2) * w).sum(axis=1))
        num = np.einsum("ki,ij,kj->k", hist[1:], data.EtE, hist[1:])
        den = np.einsum("ki,ij,kj->k", hist[1:], data.DtD, hist[1:])
        residuals = np.sqrt(np.maximum(num, 0) / np.maximum(den, 1e-300)).tolist()
        if out["resets"]:
            notes.append(f"value iteration reset to P0 {out['resets']} time(s)")
        iterations, converged, history = out["iterations"], out["converged"], steps.tolist()
        if not converged:
            raise AftcError(
                f"value iteration did not converge in {iterations} iterations "
                f"(last |P_k+1 - P_k| = {history[-1]:.3g}); raise max_iter or tol"
            )
        lam = np.linalg.eigvalsh(P)
        if lam[0] < -1e-9 * abs(lam[-1]):
            raise AftcError(
                f"value iteration converged to an indefinite P (eigenvalue "
                f"{lam[0]:.3g}): data inconsistent with a linear plant"
            )
    elif method == "pi":
        if K0 is None:
            raise AftcError("policy iteration needs a stabilising K0 (m x n); or use method='vi'")
        K0 = np.array(K0, dtype=float)
        if K0.shape != (m, n) or not np.isfinite(K0).all():
            raise AftcError(f"K0 must be a finite {m}x{n} matrix, got shape {K0.shape}")
        out = _pi(
            data,
            Q,
            R,
            K0,
            1e-12 if tol is None else tol,
            50 if max_iter is None else max_iter,
            mono_rtol,
        )
        P, K, theta = out["P"], out["K"], out["theta"]
        theta = np.concatenate([np.zeros(s), theta[s:]])  # Pd block sits at the same offset
        iterations, converged = out["iterations"], out["converged"]
        history, residuals = out["history"], out["residuals"]
        if not converged:
            raise AftcError(
                f"policy iteration did not converge in {iterations} iterations "
                f"(last |P_k - P_k-1| = {history[-1] if history else math.nan:.3g})"
            )
    else:
        raise AftcError(f"method must be 'vi' or 'pi', got {method!r}")
    offset = None
    if data.ix is not None:
        pd_ = theta[s + mn : s + mn + n]
        offset = np.linalg.solve(P, pd_) if np.linalg.cond(P) < 1e12 else None
    cl = _closed_loop_max_real(data, K)
    if method == "pi" and cl >= 0:
        raise AftcError(
            f"policy iteration result does not stabilise the data-implied plant "
            f"(max Re eig {cl:.3g}); K_0 not stabilising; use method='vi'"
        )
    prov = {**data.provenance, **dict(provenance or {})}
    return LearnResult(
        K=K,
        P=P,
        Q=Q,
        R=R,
        method=method,
        iterations=int(iterations),
        converged=bool(converged),
        residuals=[float(r) for r in residuals],
        condition_number=float(data.condition_number),
        rank=int(data.rank),
        rank_needed=int(data.rank_needed),
        n_intervals=data.n_intervals,
        interval_s=data.interval_s,
        state_names=data.state_names,
        input_names=data.input_names,
        units=dict(data.units),
        provenance=prov,
        history=[float(h) for h in history],
        affine=data.affine,
        quadrature=data.quadrature,
        window=data.window,
        offset=offset,
        closed_loop_max_real=cl,
        elapsed_s=time.perf_counter() - t0,
        notes=notes,
    )


def _check_P0(P0: Any, n: int) -> np.ndarray:
    P0 = np.array(P0, dtype=float)
    if P0.shape != (n, n) or not np.isfinite(P0).all():
        raise AftcError(f"P0 must be a finite {n}x{n} matrix, got shape {P0.shape}")
    if np.abs(P0 - P0.T).max() > 1e-10 * max(np.abs(P0).max(), 1e-300):
        raise AftcError("P0 must be symmetric")
    if np.linalg.eigvalsh(P0)[0] < -1e-12 * max(np.abs(P0).max(), 1e-300):
        raise AftcError("P0 must be positive semidefinite")
    return 0.5 * (P0 + P0.T)
