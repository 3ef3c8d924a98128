"""Least-squares identification of a continuous-time x' = A x + B u + c from logged streams.

Input: ``X (N, n)`` states and ``U (N, m)`` inputs at a fixed frame interval ``dt``; ``U[k]`` is
HELD over [t_k, t_{k+1}) (zero-order hold).

* ``method="discrete-log"`` (default): least squares for the exact discrete model
  ``x_{k+1} = Phi x_k + Gamma u_k + c_d``, then ``[[A, B, c], 0] = logm(M) / dt`` with
  ``M = [[Phi, Gamma, c_d], [0, I, 0], [0, 0, 1]]``.  Exact for ZOH linear data.
* ``method="integral"``: ``x_{k+1} - x_k = A (x_k + x_{k+1}) dt / 2 + B u_k dt + c dt``
  (trapezoid; O(dt^2) biased, but needs no logarithm).

Before fitting, the regressor ``[x_k, u_k, 1]`` (columns centred when the affine term is on, and
scaled by their RMS) must have full column rank, a condition number below ``max_condition``, each
column a variation RMS above ``rms_floor`` (in the column's units), and at least
``samples_per_parameter`` rows per unknown of a state equation.  Otherwise AftcError names the
states/inputs that were not excited enough (columns below the floor and the largest components of
the right singular vector of the smallest singular value), with the rank and condition number.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import scipy.linalg as sla

from aftc_jsb.errors import AftcError
from aftc_jsb.paper import INPUT_NAMES, STATE_NAMES, UNITS, Channels
from aftc_jsb.plant.linear_plant import zoh as zoh_discretize
from aftc_jsb.sysid.modes import sorted_eigenvalues
from aftc_jsb.validate import SettingsRecord, positive, require_keys

PAPER_STATE_NAMES = STATE_NAMES
PAPER_INPUT_NAMES = INPUT_NAMES
PAPER_UNITS = UNITS
METHODS = ("discrete-log", "integral")
MAX_CONDITION = 1e8
SAMPLES_PER_PARAMETER = 10
RMS_FLOOR = 1e-6
WEAK_COMPONENT = 0.2  # |v_j| of the weakest right singular vector worth naming
LOGM_TOL = 1e-8


# --------------------------------------------------------------------------- result


@dataclass(frozen=True, eq=False)
class IdentifiedModel:
    """Identified x' = A x + B u + c with fit, excitation and eigenvalue diagnostics."""

    A: np.ndarray
    B: np.ndarray
    c: np.ndarray
    dt: float
    method: str
    affine: bool
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    units: dict[str, str]
    n_samples: int
    residual_rms: tuple[float, ...]
    normalized_residual: tuple[float, ...]
    r2: tuple[float, ...]
    rank: int
    n_params: int
    condition_number: float
    eigenvalues: tuple[complex, ...]
    column_rms: dict[str, float] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of states."""
        return self.A.shape[0]

    @property
    def m(self) -> int:
        """Number of inputs."""
        return self.B.shape[1]

    def discrete(self, dt: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exact ZOH (Phi, Gamma, c_d) of the identified model at ``dt`` (default: its own)."""
        return zoh_discretize(self.A, self.B, self.dt if dt is None else dt, self.c)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict (eigenvalues as [re, im] pairs)."""
        return {
            "A": self.A.tolist(),
            "B": self.B.tolist(),
            "c": self.c.tolist(),
            "dt": self.dt,
            "method": self.method,
            "affine": self.affine,
            "state_names": list(self.state_names),
            "input_names": list(self.input_names),
            "units": dict(self.units),
            "n_samples": self.n_samples,
            "residual_rms": list(self.residual_rms),
            "normalized_residual": list(self.normalized_residual),
            "r2": list(self.r2),
            "rank": self.rank,
            "n_params": self.n_params,
            "condition_number": self.condition_number,
            "eigenvalues": [[z.real, z.imag] for z in self.eigenvalues],
            "column_rms": dict(self.column_rms),
        }

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any]) -> IdentifiedModel:
        """Inverse of :meth:`to_dict`; AftcError naming a missing or malformed field."""
        if not isinstance(raw, Mapping):
            raise AftcError(f"identified model must be a mapping, got {type(raw).__name__}")
        require_keys(
            "identified model", raw, [k for k in cls.__dataclass_fields__ if k != "column_rms"]
        )
        try:
            A = _frozen(np.array(raw["A"], dtype=float).reshape(len(raw["A"]), -1))
            n = A.shape[0]
            B = _frozen(np.array(raw["B"], dtype=float).reshape(n, -1))
            c = _frozen(np.array(raw["c"], dtype=float).reshape(n))
            eig = tuple(complex(float(re), float(im)) for re, im in raw["eigenvalues"])
            return cls(
                A=A,
                B=B,
                c=c,
                dt=float(raw["dt"]),
                method=str(raw["method"]),
                affine=bool(raw["affine"]),
                state_names=tuple(raw["state_names"]),
                input_names=tuple(raw["input_names"]),
                units=dict(raw["units"]),
                n_samples=int(raw["n_samples"]),
                residual_rms=tuple(float(v) for v in raw["residual_rms"]),
                normalized_residual=tuple(float(v) for v in raw["normalized_residual"]),
                r2=tuple(float(v) for v in raw["r2"]),
                rank=int(raw["rank"]),
                n_params=int(raw["n_params"]),
                condition_number=float(raw["condition_number"]),
                eigenvalues=eig,
                column_rms={str(k): float(v) for k, v in raw.get("column_rms", {}).items()},
            )
        except (TypeError, ValueError, KeyError) as exc:
            raise AftcError(f"identified model is malformed: {exc}") from None


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


# --------------------------------------------------------------------------- input checks


def _check_streams(X: Any, U: Any, dt: Any) -> tuple[np.ndarray, np.ndarray, float]:
    X = np.asarray(X, dtype=float)
    U = np.asarray(U, dtype=float)
    if X.ndim != 2 or X.shape[1] < 1:
        raise AftcError(f"X must be (N, n) with n >= 1, got shape {X.shape}")
    if U.ndim != 2:
        raise AftcError(f"U must be (N, m), got shape {U.shape}")
    if U.shape[0] != X.shape[0]:
        raise AftcError(f"X has {X.shape[0]} rows but U has {U.shape[0]}: streams must align")
    if X.shape[0] < 2:
        raise AftcError(f"need at least 2 frames, got {X.shape[0]}")
    for name, a in (("X", X), ("U", U)):
        bad = ~np.isfinite(a).all(axis=1)
        if bad.any():
            rows = np.flatnonzero(bad)
            raise AftcError(
                f"{name} has NaN/inf at row {rows[0]} ({rows.size} bad row(s)); clean the streams"
            )
    return X, U, positive("dt", dt)


def _names(
    given: Sequence[str] | None, count: int, paper: tuple[str, ...], prefix: str, label: str
) -> tuple[str, ...]:
    if given is None:
        return paper if count == len(paper) else tuple(f"{prefix}{i}" for i in range(count))
    names = tuple(str(s) for s in given)
    if len(names) != count:
        raise AftcError(f"{label} has {len(names)} names for {count} columns")
    if len(set(names)) != len(names):
        raise AftcError(f"{label} {names} has duplicates")
    return names


def _units(names: Sequence[str], given: Mapping[str, str] | None) -> dict[str, str]:
    units = {k: PAPER_UNITS[k] for k in names if k in PAPER_UNITS}
    if given:
        unknown = sorted(set(given) - set(names))
        if unknown:
            raise AftcError(f"units given for unknown column(s) {unknown}")
        units.update({str(k): str(v) for k, v in given.items()})
    return units


# --------------------------------------------------------------------------- regressor


@dataclass(frozen=True)
class _Regressor:
    Z: np.ndarray  # (rows, p) raw regressor
    Y: np.ndarray  # (rows, n) targets: state increments
    labels: tuple[str, ...]  # "state 'dv'", "input 'de'", "constant"
    names: tuple[str, ...]  # column names for column_rms
    affine: bool


def same_episode(n_frames: int, episodes: Any = None) -> np.ndarray:
    """Mask of the transitions k -> k+1 that stay inside one episode (all when None)."""
    if episodes is None:
        return np.ones(n_frames - 1, dtype=bool)
    ep = np.asarray(episodes)
    if ep.shape != (n_frames,):
        raise AftcError(f"episodes must have one index per frame ({n_frames}), got {ep.shape}")
    return ep[1:] == ep[:-1]


def _regressor(
    X: np.ndarray,
    U: np.ndarray,
    method: str,
    affine: bool,
    sn: tuple,
    un: tuple,
    keep: np.ndarray | None = None,
) -> _Regressor:
    x0, x1, u0 = X[:-1], X[1:], U[:-1]
    if keep is not None:
        x0, x1, u0 = x0[keep], x1[keep], u0[keep]
    xs = x0 if method == "discrete-log" else 0.5 * (x0 + x1)
    cols = [xs, u0] + ([np.ones((xs.shape[0], 1))] if affine else [])
    labels = tuple(f"state '{s}'" for s in sn) + tuple(f"input '{u}'" for u in un)
    names = sn + un
    if affine:
        labels += ("constant",)
    return _Regressor(np.hstack(cols), x1 - x0, labels, names, affine)


def _scaling(reg: _Regressor) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(centre, scale, variation RMS) per column; the constant column stays (0, 1)."""
    Z = reg.Z
    p = Z.shape[1]
    n_var = p - 1 if reg.affine else p
    centre = np.zeros(p)
    if reg.affine:
        centre[:n_var] = Z[:, :n_var].mean(axis=0)
    spread = np.sqrt(np.mean((Z - centre) ** 2, axis=0))
    scale = np.where(spread > 0.0, spread, 1.0)
    if reg.affine:
        scale[-1] = 1.0
        spread[-1] = 1.0
    return centre, scale, spread


def _svd_stats(Zs: np.ndarray, max_condition: float) -> tuple[int, float, np.ndarray]:
    """(rank, condition number, weak right singular vectors as rows, smallest last).

    Weak: beyond the numerical rank or with singular value below s_max / max_condition; at
    least the smallest one.
    """
    rows, p = Zs.shape
    _, s, Vt = np.linalg.svd(Zs, full_matrices=rows < p)  # full Vt only when rows < p
    s_full = np.concatenate([s, np.zeros(p - s.size)])
    tol = s_full[0] * max(rows, p) * np.finfo(float).eps
    rank = int(np.sum(s_full > tol))
    cond = float(s_full[0] / s_full[-1]) if s_full[-1] > 0.0 else math.inf
    weak = np.flatnonzero((s_full <= tol) | (s_full * max_condition < s_full[0]))
    if weak.size == 0:
        weak = np.array([p - 1])
    return rank, cond, Vt[weak]


def _weak_direction(V: np.ndarray, labels: Sequence[str]) -> str:
    """Signed components of the weakest direction, or participations in a weak subspace."""
    v = V[-1] if V.shape[0] == 1 else np.sqrt(np.sum(V**2, axis=0))
    order = np.argsort(-np.abs(v))
    parts = [f"{labels[j]} {v[j]:+.2f}" for j in order if abs(v[j]) >= WEAK_COMPONENT]
    if V.shape[0] == 1:
        head = "weakest regressor direction (right singular vector of the smallest singular value)"
    else:
        head = f"weak regressor subspace of dimension {V.shape[0]} (participation per column)"
    return f"{head}: {', '.join(parts[:6])}"


def _excitation_check(
    reg: _Regressor,
    centre: np.ndarray,
    scale: np.ndarray,
    spread: np.ndarray,
    limits: tuple[float, int, float],
) -> tuple[int, float]:
    """Raise AftcError naming unexcited columns unless the regressor is fit for least squares."""
    max_condition, per_param, rms_floor = limits
    rows, p = reg.Z.shape
    rank, cond, V = _svd_stats((reg.Z - centre) / scale, max_condition)
    n_var = p - 1 if reg.affine else p
    low = [j for j in range(n_var) if spread[j] < rms_floor]
    problems = []
    if low:
        listed = ", ".join(f"{reg.labels[j]} RMS {spread[j]:.3g}" for j in low)
        problems.append(f"not excited (variation RMS < floor {rms_floor:g}): {listed}")
    if rank < p or cond > max_condition:
        problems.append(_weak_direction(V, reg.labels))
    if rows < per_param * p:
        problems.append(
            f"record too short: {rows} transitions for {p} parameters per state equation "
            f"(need >= {per_param * p} = {per_param}x)"
        )
    if problems:
        raise AftcError(
            "not enough excitation to identify A, B: "
            + "; ".join(problems)
            + f"; regressor rank {rank} (needed {p}), condition number {cond:.3g} "
            f"(limit {max_condition:g}, columns scaled by RMS)"
        )
    return rank, cond


def _solve(reg: _Regressor, centre: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Theta (p, n) with Y ~ Z Theta, solved on the centred, RMS-scaled regressor."""
    theta_s, *_ = np.linalg.lstsq((reg.Z - centre) / scale, reg.Y, rcond=None)
    theta = theta_s / scale[:, None]
    if reg.affine:
        theta[-1] -= centre @ theta
    return theta


# --------------------------------------------------------------------------- continuous model


def _log_model(
    theta: np.ndarray, n: int, m: int, dt: float, affine: bool
) -> tuple[np.ndarray, ...]:
    D = theta.T
    Phi = np.eye(n) + D[:, :n]
    mu = np.linalg.eigvals(Phi)
    bad = (np.abs(mu) < 1e-12) | ((mu.real <= 0.0) & (np.abs(mu.imag) < 1e-12))
    if bad.any():
        raise AftcError(
            f"identified Phi has eigenvalue {mu[bad][0]:.3g} on the closed negative real axis: "
            "no real logarithm (data not ZOH-linear or dt too coarse); try method='integral'"
        )
    M = np.eye(n + m + 1)
    M[:n, : n + m] = np.hstack([Phi, D[:, n : n + m]])
    if affine:
        M[:n, -1] = D[:, -1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        L = sla.logm(M)
    if np.iscomplexobj(L):
        if np.max(np.abs(L.imag)) > LOGM_TOL * max(1.0, np.max(np.abs(L.real))):
            raise AftcError("matrix logarithm of the discrete model is not real; try 'integral'")
        L = L.real
    L = L / dt
    return L[:n, :n], L[:n, n : n + m], L[:n, -1] if affine else np.zeros(n)


def _integral_model(
    theta: np.ndarray, n: int, m: int, dt: float, affine: bool
) -> tuple[np.ndarray, ...]:
    D = theta.T / dt
    return D[:, :n], D[:, n : n + m], D[:, -1] if affine else np.zeros(n)


def _fit_stats(
    X: np.ndarray,
    U: np.ndarray,
    A: np.ndarray,
    B: np.ndarray,
    c: np.ndarray,
    dt: float,
    keep: np.ndarray | None = None,
) -> tuple[tuple[float, ...], ...]:
    """Per state: one-step residual RMS (exact ZOH prediction), normalised residual, R^2."""
    Phi, Gamma, cd = zoh_discretize(A, B, dt, c)
    keep = np.ones(X.shape[0] - 1, dtype=bool) if keep is None else keep
    inc = (X[1:] - X[:-1])[keep]
    res = (X[1:] - (X[:-1] @ Phi.T + U[:-1] @ Gamma.T + cd))[keep]
    return residual_stats(res, inc)


def residual_stats(res: np.ndarray, inc: np.ndarray) -> tuple[tuple[float, ...], ...]:
    """Per state: RMS of the one-step residuals ``res``, their ratio to the RMS of the
    increments ``inc`` (normalised residual) and R^2 of the increments."""
    rms = np.sqrt(np.mean(res**2, axis=0))
    inc_rms = np.sqrt(np.mean(inc**2, axis=0))
    ss_tot = np.sum((inc - inc.mean(axis=0)) ** 2, axis=0)
    ss_res = np.sum(res**2, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        norm = np.where(inc_rms > 0.0, rms / inc_rms, np.where(rms > 0.0, np.inf, 0.0))
        r2 = np.where(ss_tot > 0.0, 1.0 - ss_res / ss_tot, np.where(ss_res > 0.0, -np.inf, 1.0))
    return tuple(map(float, rms)), tuple(map(float, norm)), tuple(map(float, r2))


@dataclass(frozen=True)
class FitSettings(SettingsRecord):
    """How :func:`identify` fits, and the excitation it demands of the data (module doc).

    Parameters
    ----------
    method : {"discrete-log", "integral"}
        The exact discrete model and its matrix logarithm, or the trapezoid increments.
    affine : bool
        Fit the constant term c (a trim offset) too.
    max_condition : float
        Largest condition number of the scaled regressor.
    samples_per_parameter : int
        Fewest rows per unknown of a state equation.
    rms_floor : float
        Smallest variation RMS of a regressor column, in its units.
    """

    method: str = "discrete-log"
    affine: bool = True
    max_condition: float = MAX_CONDITION
    samples_per_parameter: int = SAMPLES_PER_PARAMETER
    rms_floor: float = RMS_FLOOR

    WHAT: ClassVar[str] = "fit settings"  # how a refusal of its table names it


def identify(
    X: np.ndarray,
    U: np.ndarray,
    dt: float,
    settings: FitSettings = FitSettings(),
    *,
    channels: Channels | None = None,
    episodes: Any = None,
) -> IdentifiedModel:
    """Fit x' = A x + B u (+ c) to ZOH streams; AftcError if the data cannot support it.

    Parameters
    ----------
    X, U : ndarray
        States (N, n) and inputs (N, m), one row per frame of ``dt`` seconds.
    dt : float
        The frame interval (s).
    settings : FitSettings
        The method, the affine term and the excitation demanded of the data.
    channels : Channels, optional
        Names and units of the columns (default: the paper's).
    episodes : array_like, optional
        One index per frame: transitions between two episodes are not fitted.
    """
    method, affine = settings.method, settings.affine
    ch = channels or Channels()
    if method not in METHODS:
        raise AftcError(f"method = {method!r} unknown: use one of {METHODS}")
    X, U, dt = _check_streams(X, U, dt)
    n, m = X.shape[1], U.shape[1]
    sn = _names(ch.state_names, n, PAPER_STATE_NAMES, "x", "state_names")
    un = _names(ch.input_names, m, PAPER_INPUT_NAMES, "u", "input_names")
    unit_map = _units(sn + un, ch.units)
    keep = same_episode(X.shape[0], episodes)
    reg = _regressor(X, U, method, affine, sn, un, keep)
    centre, scale, spread = _scaling(reg)
    limits = (
        float(settings.max_condition),
        int(settings.samples_per_parameter),
        float(settings.rms_floor),
    )
    rank, cond = _excitation_check(reg, centre, scale, spread, limits)
    theta = _solve(reg, centre, scale)
    build = _log_model if method == "discrete-log" else _integral_model
    A, B, c = build(theta, n, m, dt, affine)
    rms, norm, r2 = _fit_stats(X, U, A, B, c, dt, keep)
    return IdentifiedModel(
        A=_frozen(A),
        B=_frozen(B),
        c=_frozen(c),
        dt=dt,
        method=method,
        affine=affine,
        state_names=sn,
        input_names=un,
        units=unit_map,
        n_samples=reg.Z.shape[0],
        residual_rms=rms,
        normalized_residual=norm,
        r2=r2,
        rank=rank,
        n_params=reg.Z.shape[1],
        condition_number=cond,
        eigenvalues=tuple(complex(z) for z in sorted_eigenvalues(A)),
        column_rms={name: float(spread[j]) for j, name in enumerate(reg.names)},
    )
