"""The learning data of (19)-(21), built once from logged streams; neither A nor B is used.

Along any trajectory of x' = A x + B u (+ d) and for any symmetric P,

    x(t_b)^T P x(t_b) - x(t_a)^T P x(t_a)
        = int x^T (A^T P + P A) x dt + 2 int x^T P B u dt (+ 2 int x^T P d dt),

so interval data (the "dxx", "Ixx", "Ixu", "Ix" matrices) turn the Riccati equation (19)/(21)
into least-squares problems.  The data matrices do not depend on (Q, R): re-learning for another
weighting (e.g. the paper's R = 0.01 I after 15 s, docs/errata.md, item 8) needs no new flight.

Quadrature (see ``quadrature``): ``"corrected"`` (default) leaves O(h^4), about 1e-8 relative
gain error at 120 Hz versus 2e-5 .. 7e-5 for the plain ``"trapezoid"``.  ``window="smooth"``
modulates each interval by sin^2: far less sensitive to measurement noise.
Affine term (default on): a constant offset (trim error in x or u) makes x' = A x + B u + d, so
d(x^T P x) gains 2 x^T P d; the n columns int x dt absorb it exactly (int u dt and int 1 dt have
zero true coefficient and are not used; no int u u^T term appears either).
Rank / persistence of excitation is checked once on the column-normalised regressor; a
deficiency raises AftcError naming the rank, the rank needed, the condition number and the
channels that carry the null space.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aftc_jsb.errors import AftcError
from aftc_jsb.learning.quadrature import Rows, box_rows, outer, smooth_rows
from aftc_jsb.learning.settings import DataOptions
from aftc_jsb.learning.svec import n_sym, phi, svec, triu, unsvec
from aftc_jsb.paper import INPUT_NAMES, STATE_NAMES, UNITS, Channels
from aftc_jsb.sysid.segments import episode_bounds
from aftc_jsb.validate import integer, positive

PAPER_STATE_NAMES = STATE_NAMES
PAPER_INPUT_NAMES = INPUT_NAMES
PAPER_UNITS = UNITS
MIN_INTERVALS = 60


def _finite_rows(name: str, a: np.ndarray) -> None:
    """Refuse NaN/inf, naming the first bad row and the count."""
    bad = ~np.isfinite(a)
    if bad.ndim > 1:
        bad = bad.any(axis=tuple(range(1, bad.ndim)))
    if bad.any():
        idx = np.flatnonzero(bad)
        raise AftcError(
            f"{name} has NaN/inf at row {idx[0]} ({idx.size} bad row(s)); clean the streams first"
        )


def _default_names(k: int, paper: tuple[str, ...], prefix: str) -> tuple[str, ...]:
    """The paper's names when k matches them, else prefix1 .. prefixk."""
    return paper if k == len(paper) else tuple(f"{prefix}{i + 1}" for i in range(k))


def _check_names(
    kind: str, names: Sequence[str] | None, k: int, paper: tuple[str, ...], prefix: str
) -> tuple[str, ...]:
    """k distinct channel names (defaults when None)."""
    if names is None:
        return _default_names(k, paper, prefix)
    names = tuple(str(s) for s in names)
    if len(names) != k:
        raise AftcError(f"{kind} names {list(names)} do not match the {k} data columns")
    if len(set(names)) != k:
        raise AftcError(f"{kind} names must be distinct, got {list(names)}")
    return names


def default_units(state_names: Sequence[str], input_names: Sequence[str]) -> dict[str, str]:
    """Units of the paper's names (m/s, deg, deg/s, deg, m; deg, deg, %; docs/errata.md, item 9)."""
    return {s: PAPER_UNITS[s] for s in (*state_names, *input_names) if s in PAPER_UNITS}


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
        """Factor the regressor once (rank check included)."""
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
        iu, ju = triu(n)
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
        """SVD of the regressor: rank, condition number, G = pinv(Theta) dxx, residual forms."""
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
        """One line naming the rank, the rank needed and the channels in the null space."""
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


def _smooth_defaults(
    n_frames: int, interval_frames: int | None, stride_frames: int | None, p: int
) -> tuple[int | None, int | None]:
    """Smooth windows default to twice the box length and overlap by 3/4."""
    if interval_frames is None:
        interval_frames = 2 * max(1, (n_frames - 2) // max(MIN_INTERVALS, 2 * p))
    if stride_frames is None:
        stride_frames = max(1, integer("interval_frames", interval_frames, 1) // 4)
    return interval_frames, stride_frames


def _windows(
    n_frames: int, interval_frames: int | None, stride_frames: int | None, p: int
) -> tuple[int, np.ndarray, np.ndarray]:
    """Interval start/end frame indices; frames 0 and n_frames-1 are kept as neighbours."""
    usable = n_frames - 2
    if interval_frames is None:
        interval_frames = max(1, usable // max(MIN_INTERVALS, 2 * p))
    L = integer("interval_frames", interval_frames, minimum=1)
    stride = L if stride_frames is None else integer("stride_frames", stride_frames, minimum=1)
    n_rows = (usable - L) // stride + 1 if usable >= L else 0
    if n_rows < p + 1:
        raise AftcError(
            f"{n_frames} frames give {n_rows} intervals of {L} frames, need > {p} "
            "(the unknown count): use longer streams or shorter intervals"
        )
    a = 1 + stride * np.arange(n_rows)
    return L, a, a + L


def _check_streams(
    t: Any, X: Any, U: Any, bounds: list[tuple[int, int]] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Finite t (N,), X (N, n), U (N, m), t strictly increasing in each episode; steps h."""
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
    inside = np.ones(h.size, dtype=bool)
    for lo, _ in (bounds or [])[1:]:
        inside[lo - 1] = False  # the step from one episode to the next is no step
    if (h[inside] <= 0).any():
        row = int(np.flatnonzero((h <= 0) & inside)[0]) + 1
        raise AftcError(f"t must increase strictly within an episode (row {row})")
    if not inside.all():
        h = h.copy()
        h[~inside] = float(np.median(h[inside])) if inside.any() else 1.0
    return t, X, U, h


def _frame_step(h: np.ndarray, window: str, quadrature: str) -> tuple[float, str, list[str]]:
    """(dt, quadrature, notes): non-uniform frames refuse the smooth window, drop the correction."""
    notes: list[str] = []
    dt = float(np.median(h))
    if np.abs(h - dt).max() > 1e-6 * dt:
        if window == "smooth":
            raise AftcError("window='smooth' needs uniform frames (t has varying steps)")
        if quadrature == "corrected":
            notes.append("frames not uniform: corrected quadrature replaced by trapezoid")
            quadrature = "trapezoid"
    return dt, quadrature, notes


def _smooth_rows(
    X: np.ndarray,
    U: np.ndarray,
    XX: np.ndarray,
    dt: float,
    L: int,
    a: np.ndarray,
    bounds: list[tuple[int, int]],
    quadrature: str,
) -> Rows:
    """Smooth-window rows computed episode by episode (windows never leave their episode)."""
    parts = []
    for lo, hi in bounds:
        mine = a[(a >= lo) & (a < hi)] - lo
        if mine.size:
            parts.append(smooth_rows(X[lo:hi], U[lo:hi], XX[lo:hi], dt, L, mine, quadrature))
    dxx, ixx, ixu, ix, iw = zip(*parts, strict=True)
    return np.concatenate(dxx), np.concatenate(ixx), np.concatenate(ixu), _joined(ix), _joined(iw)


def _joined(pieces: tuple[np.ndarray | None, ...]) -> np.ndarray | None:
    """The episodes' pieces of one optional row end to end; None where the row is not used
    (then in every episode: they share affine and quadrature)."""
    arrays = [p for p in pieces if p is not None]
    return np.concatenate(arrays) if arrays else None


def _episode_windows(
    bounds: list[tuple[int, int]], interval_frames: int | None, stride: int | None, p: int
) -> tuple[int, np.ndarray, np.ndarray]:
    """Interval starts/ends inside each episode (an interval never spans two episodes)."""
    if len(bounds) == 1:
        return _windows(bounds[0][1], interval_frames, stride, p)
    if interval_frames is None:
        raise AftcError("episodic streams need interval_frames (intervals per episode)")
    starts, ends = [], []
    for lo, hi in bounds:
        L = integer("interval_frames", interval_frames, minimum=1)
        step = L if stride is None else integer("stride_frames", stride, minimum=1)
        usable = hi - lo - 2
        rows = (usable - L) // step + 1 if usable >= L else 0
        a = lo + 1 + step * np.arange(max(rows, 0))
        starts.append(a)
        ends.append(a + L)
    a, b = np.concatenate(starts), np.concatenate(ends)
    if a.size < p + 1:
        raise AftcError(
            f"{len(bounds)} episodes give {a.size} intervals of {interval_frames} frames, need "
            f"> {p} (the unknown count): use longer episodes or shorter intervals"
        )
    return int(interval_frames), a.astype(int), b.astype(int)


def _channel_rms(
    X: np.ndarray, U: np.ndarray, state_names: Sequence[str], input_names: Sequence[str]
) -> dict[str, float]:
    """Root-mean-square of each logged channel, keyed x_<state>, u_<input>."""
    rms = np.sqrt(np.mean(np.hstack([X, U]) ** 2, axis=0))
    names = [f"x_{s}" for s in state_names] + [f"u_{s}" for s in input_names]
    return {k: float(v) for k, v in zip(names, rms, strict=True)}


def build_learning_data(
    t: Any,
    X: np.ndarray | None = None,
    U: np.ndarray | None = None,
    options: DataOptions | None = None,
    *,
    channels: Channels | None = None,
    provenance: Mapping[str, Any] | None = None,
    episodes: Any = None,
) -> LearningData:
    """Build dxx, Ixx, Ixu (and Ix) once from streams (arrays or a DataFrame) for (19)-(21).

    Parameters
    ----------
    t : ndarray or DataFrame
        Frame times (N,), or streams with columns t, x_<state>, u_<input> (then X and U are
        left out).
    X, U : ndarray, optional
        States (N, n) and inputs (N, m); ``U[k]`` is held over [t_k, t_k+1).
    options : DataOptions, optional
        Window, quadrature, interval length and stride, affine term, rank tolerance (default
        ``DataOptions()``: box window, corrected quadrature, automatic intervals).
    channels : Channels, optional
        Names and units of the columns (default: the paper's).
    provenance : mapping, optional
        Recorded with the data and the learned result.
    episodes : array_like, optional
        One non-decreasing index per frame: separate trajectories; no interval (integral or
        end difference) spans two of them.
    """
    opt = DataOptions() if options is None else options
    ch = Channels() if channels is None else channels
    state_names, input_names = ch.state_names, ch.input_names
    if not isinstance(t, np.ndarray) and hasattr(t, "columns"):
        state_names = tuple(state_names or PAPER_STATE_NAMES)
        input_names = tuple(input_names or PAPER_INPUT_NAMES)
        provenance = {"source": "DataFrame", **dict(provenance or {})}
        t, X, U = streams_arrays(t, state_names, input_names)
    interval_frames, stride_frames = opt.interval_frames, opt.stride_frames
    affine, quadrature, window = opt.affine, opt.quadrature, opt.window
    bounds = episode_bounds(episodes, np.asarray(t).shape[0])
    t, X, U, h = _check_streams(t, X, U, bounds)
    n, m = X.shape[1], U.shape[1]
    state_names = _check_names("state", state_names, n, PAPER_STATE_NAMES, "x")
    input_names = _check_names("input", input_names, m, PAPER_INPUT_NAMES, "u")
    p = n_sym(n) + m * n + (n if affine else 0)
    if window == "smooth":
        interval_frames, stride_frames = _smooth_defaults(t.size, interval_frames, stride_frames, p)
    L, a, b = _episode_windows(bounds, interval_frames, stride_frames, p)
    rank_rtol = positive("rank_rtol", opt.rank_rtol)
    dt, quadrature, notes = _frame_step(h, window, quadrature)
    XX = outer(X)
    if window == "smooth":
        dxx, ixx, ixu, ix, iw = _smooth_rows(X, U, XX, dt, L, a, bounds, quadrature)
        ix = ix if affine else None
    else:
        dxx, ixx, ixu, ix, iw = box_rows(X, U, XX, h, dt, (a, b), affine, quadrature)
    return LearningData(
        n=n,
        m=m,
        dxx=dxx,
        ixx=ixx,
        ixu=ixu,
        ix=ix,
        iw=iw,
        lengths=(b - a) * dt if len(bounds) > 1 else t[b] - t[a],
        dt=dt,
        interval_frames=L,
        quadrature=quadrature,
        state_names=state_names,
        input_names=input_names,
        units=dict(ch.units) if ch.units is not None else default_units(state_names, input_names),
        provenance=dict(provenance or {}),
        rank_rtol=rank_rtol,
        notes=notes,
        channel_rms=_channel_rms(X, U, state_names, input_names),
        window=window,
    )


@dataclass(frozen=True, eq=False)
class IntervalIntegrals:
    """Interval end states and integrals (e.g. exact ones) of N intervals, for
    :func:`learning_data_from_integrals`.

    Parameters
    ----------
    x_start, x_end : ndarray
        x(t_a) and x(t_b) of every interval (N, n).
    ixx : ndarray
        int x x^T dt over every interval (N, n, n).
    ixu : ndarray
        int x u^T dt (N, n, m).
    lengths : ndarray
        Interval lengths in s (N,).
    ix : ndarray, optional
        int x dt (N, n), the affine term's regressor (None: no affine term).
    """

    x_start: np.ndarray
    x_end: np.ndarray
    ixx: np.ndarray
    ixu: np.ndarray
    lengths: np.ndarray
    ix: np.ndarray | None = None


def learning_data_from_integrals(
    integrals: IntervalIntegrals,
    *,
    dt: float = 0.0,
    channels: Channels | None = None,
    provenance: Mapping[str, Any] | None = None,
    rank_rtol: float = 1e-8,
) -> LearningData:
    """LearningData from interval end states and (e.g. exact) integrals; ``channels``: names
    and units of the columns (default: the paper's)."""
    x_start, x_end = np.asarray(integrals.x_start, float), np.asarray(integrals.x_end, float)
    ixx, ixu = np.asarray(integrals.ixx, float), np.asarray(integrals.ixu, float)
    ix, ch = integrals.ix, Channels() if channels is None else channels
    if x_start.ndim != 2 or ixu.ndim != 3:
        raise AftcError(f"need x_start (N, n), ixu (N, n, m); got {x_start.shape}, {ixu.shape}")
    N, n = x_start.shape
    m = ixu.shape[2]
    if x_end.shape != (N, n) or ixx.shape != (N, n, n) or ixu.shape != (N, n, m):
        raise AftcError("integral arrays do not have matching (N, n, m) shapes")
    for name, a in (("x_start", x_start), ("x_end", x_end), ("ixx", ixx), ("ixu", ixu)):
        _finite_rows(name, a)
    sn = _check_names("state", ch.state_names, n, PAPER_STATE_NAMES, "x")
    un = _check_names("input", ch.input_names, m, PAPER_INPUT_NAMES, "u")
    dxx = phi(x_end[:, :, None] * x_end[:, None, :] - x_start[:, :, None] * x_start[:, None, :])
    lengths = np.asarray(integrals.lengths, float)
    if lengths.shape != (N,):
        raise AftcError(f"lengths must have shape ({N},), got {lengths.shape}")
    if not np.all(lengths > 0):
        raise AftcError("lengths must be positive (finite interval lengths in s)")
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
        units=dict(ch.units) if ch.units is not None else default_units(sn, un),
        provenance=dict(provenance or {}),
        rank_rtol=rank_rtol,
    )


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
