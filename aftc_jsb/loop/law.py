"""Control laws on one interface, evaluated once per frame: the readable reference form.

The per-frame path is ``compute(t, x, out)`` (writes u into ``out``) followed by
``advance(t, x, dt)`` (integrates the law's own states over ``[t, t + dt)``).
Neither allocates arrays: every vector lives in a buffer made at construction. The
arithmetic is :mod:`aftc_jsb.loop.equations`, the same functions the compiled frame calls.

Laws:

- :class:`AdaptiveLaw`, the paper's (23) with (26)-(28) and adaptation (30)-(31),
  errata 1-3 applied (docs/errata.md);
- :class:`LqrLaw`, the fixed baseline ``u = -K_t x``;
- :class:`NoControl`, ``u = 0``.

Integral action (``integral=("dh",)``, docs/integral_action.md): the adaptive and LQR laws
keep integrator states z = int x_i dt (trapezoid per frame, z = 0 at the first ``compute``)
and act on xi = [x; z] with K_t of m x (n + q): every K_t x of (23)-(31) is K_t xi.

An R schedule ``[(t_switch, R, K_t), ...]`` switches R and K_t at given times
(docs/errata.md, item 8: K_t kept, or re-learned for the new R, as the caller supplies).
"""

from __future__ import annotations

import math
import numbers
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from aftc_jsb.errors import AftcError
from aftc_jsb.loop.equations import (
    DEFAULT_BOUND,
    GUARD_ANTI_WINDUP,
    GUARD_BOUNDARY_LAYER,
    GUARD_PROJECTION,
    GUARDS,
    LAW_ADAPTIVE,
    LAW_LQR,
    TERM_K1,
    TERM_K2,
    TERM_K3,
    advance_estimates,
    advance_integrals,
    control_terms,
    divergence_message,
    estimate_ok,
    guard_bits,
    norm_rkx,
    project_estimates,
)
from aftc_jsb.loop.gamma import (
    ConstantGamma,
    ExpGamma,
    GammaFn,
    GammaSpec,
    gamma_from_spec,
    gamma_to_dict,
)
from aftc_jsb.loop.schedule import Schedule, ScheduleEntry
from aftc_jsb.plant.coords import STATE_NAMES
from aftc_jsb.validate import nonnegative, positive

__all__ = [
    "DEFAULT_BOUND",
    "AdaptiveLaw",
    "AdaptiveSettings",
    "ConstantGamma",
    "ControlLaw",
    "ExpGamma",
    "LawState",
    "LqrLaw",
    "NoControl",
    "gamma_from_spec",
]


@dataclass(frozen=True)
class LawState:
    """Snapshot of a law's adaptive states: the estimates hold at time t."""

    t: float
    k4_hat: float
    k5_hat: float

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


class ControlLaw(ABC):
    """A control law evaluated once per frame: ``compute`` then ``advance``.

    ``compute(t, x, out)`` writes u(t) into the caller's ``out`` (shape (m,)) and
    returns it; ``advance(t, x, dt)`` integrates internal states over
    ``[t, t + dt)`` after ``compute``. ``diverged``/``reason`` tell the runner to stop.
    """

    name: str = "law"
    m: int
    n: int

    @abstractmethod
    def reset(self) -> None:
        """Return to the initial state (estimates, schedule position, flags)."""

    @abstractmethod
    def compute(self, t: float, x: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Write u(t) for state x into ``out`` (float64, shape (m,)) and return ``out``."""

    def advance(self, t: float, x: np.ndarray, dt: float) -> None:
        """Integrate internal states over [t, t + dt); a no-op for laws without states."""
        _check_dt(dt)

    @abstractmethod
    def to_dict(self) -> dict[str, Any]:
        """The law's parameters, JSON-ready, for run summaries."""

    @property
    def k4_hat(self) -> float:
        """Estimate k4_hat of (27), (30); nan for laws without it."""
        return math.nan

    @property
    def k5_hat(self) -> float:
        """Estimate k5_hat of (28), (31); nan for laws without it."""
        return math.nan

    @property
    def diverged(self) -> bool:
        """True once the law has overflowed; the runner should stop."""
        return False

    @property
    def reason(self) -> str:
        """Why ``diverged`` was set ('' otherwise)."""
        return ""

    def snapshot(self) -> LawState:
        """(t, k4_hat, k5_hat) now; t is where the estimates hold (0 before any frame)."""
        return LawState(0.0, self.k4_hat, self.k5_hat)

    def _check_out(self, out: np.ndarray) -> None:
        if not isinstance(out, np.ndarray) or out.shape != (self.m,) or out.dtype != np.float64:
            raise AftcError(f"out must be a float64 array of shape ({self.m},)")

    def _check_x(self, x: np.ndarray) -> None:
        if not isinstance(x, np.ndarray) or x.shape != (self.n,) or x.dtype != np.float64:
            raise AftcError(f"x must be a float64 vector of length {self.n}")


class NoControl(ControlLaw):
    """u = 0 (the open-loop reference)."""

    name = "none"

    def __init__(self, m: int, n: int | None = None) -> None:
        if isinstance(m, bool) or not isinstance(m, numbers.Integral) or m < 1:
            raise AftcError(f"m (number of inputs) must be a positive integer, got {m!r}")
        if n is not None and (isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1):
            raise AftcError(f"n (number of states) must be a positive integer, got {n!r}")
        self.m = int(m)
        self.n = -1 if n is None else int(n)

    def reset(self) -> None:
        """Nothing to reset."""

    def compute(self, t: float, x: np.ndarray, out: np.ndarray) -> np.ndarray:
        """u = 0."""
        self._check_out(out)
        if self.n >= 0 and x.shape != (self.n,):
            raise AftcError(f"x must have shape ({self.n},), got {x.shape}")
        out.fill(0.0)
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"law": self.name, "m": self.m, "n": None if self.n < 0 else self.n}


class _Flagged(ControlLaw):
    """Shared divergence flag, schedule and integral-action plumbing."""

    _schedule: Schedule
    integral: tuple[str, ...] = ()

    def _init_flags(self) -> None:
        self._diverged = False
        self._reason = ""

    def _init_integral(self, integral: Sequence[str]) -> None:
        """The integrated states (names in STATE_NAMES), n = gain width - q, and buffers."""
        self.integral = _integral_states(integral, self._schedule.n)
        self._q = q = len(self.integral)
        self.m, self.n = self._schedule.m, self._schedule.n - q
        self._index = np.array([STATE_NAMES.index(s) for s in self.integral], dtype=float)
        self._xi = np.zeros(self._schedule.n)  # [x; z]
        self._y_prev = np.zeros(q)  # the integrated states at the last compute
        self._z_view = _read_only_view(self._xi[self.n :])

    def _reset_integral(self) -> None:
        """z = 0; the next ``compute`` is the integrators' start (t = 0)."""
        self._xi.fill(0.0)
        self._started, self._advanced, self._dt_pending = False, False, 0.0

    def _advance_integral(self, dt: float, held: bool = False) -> None:
        """The frame [t, t + dt) passed (z held over it: ``held``); the next ``compute``
        completes z's step, since the trapezoid needs x(t + dt)."""
        self._advanced = True
        if not held:
            self._dt_pending += dt

    @property
    def z(self) -> np.ndarray:
        """The integrator states z at the last ``compute`` (read-only; empty without them)."""
        return self._z_view

    def _xi_now(self, x: np.ndarray, advance: bool) -> np.ndarray:
        """xi = [x; z] (x itself without integrals); ``advance``: z first completes the
        pending frame (:func:`aftc_jsb.loop.equations.advance_integrals`, 0 at the start)."""
        if not self._q:
            return x
        xi = self._xi
        xi[: self.n] = x
        if advance and (not self._started or self._advanced):
            advance_integrals(
                xi, self.n, self._index, self._q, self._y_prev, self._dt_pending, not self._started
            )
            self._started, self._advanced, self._dt_pending = True, False, 0.0
        return xi

    @property
    def diverged(self) -> bool:
        return self._diverged

    @property
    def reason(self) -> str:
        return self._reason

    def _flag(self, reason: str) -> None:
        if not self._diverged:
            self._diverged = True
            self._reason = reason

    @property
    def K_t(self) -> np.ndarray:
        """K_t in force at the last ``compute`` (read-only)."""
        return self._schedule.segments[self._schedule.index].K_t

    @property
    def R(self) -> np.ndarray | None:
        """R in force at the last ``compute`` (read-only; None if the LQR law has none)."""
        return self._schedule.segments[self._schedule.index].R

    @property
    def active_segment(self) -> int:
        """Index of the schedule segment in force at the last ``compute`` (0: initial)."""
        return self._schedule.index


class LqrLaw(_Flagged):
    """Fixed LQR baseline u = -K_t x (20), optionally with a K_t schedule.

    ``R_schedule`` has the adaptive law's structure ``[(t_switch, R, K_t)]``; R is
    only recorded (it may be None), K_t None keeps the previous gain.
    """

    name = "lqr"

    def __init__(
        self,
        K_t: Any,
        R: Any | None = None,
        R_schedule: Sequence[ScheduleEntry] | None = None,
        integral: Sequence[str] = (),
    ) -> None:
        self._schedule = Schedule(K_t, R, R_schedule, need_R=False)
        self._init_integral(integral)
        self._terms = np.zeros((3, self.m))
        self.reset()

    def reset(self) -> None:
        """Back to the first segment; z = 0; clear the flag."""
        self._schedule.index = 0
        self._reset_integral()
        self._init_flags()

    def compute(self, t: float, x: np.ndarray, out: np.ndarray) -> np.ndarray:
        """u = -K_t xi (xi = [x; z], x without integrals) with the K_t in force at t."""
        self._check_out(out)
        self._check_x(x)
        seg = self._schedule.locate(t)
        xi = self._xi_now(x, advance=True)
        _, ok = control_terms(LAW_LQR, seg.M, xi, 1.0, (0.0, 0.0), 1.0, (self._terms, out))
        if not ok:
            self._flag(divergence_message(0.0, 0.0, math.inf))
        return out

    def advance(self, t: float, x: np.ndarray, dt: float) -> None:
        """Integrate z over [t, t + dt) (the next ``compute``, seeing x(t + dt), completes it)."""
        _check_dt(dt)
        self._advance_integral(dt)

    def to_dict(self) -> dict[str, Any]:
        seg0 = self._schedule.segments[0]
        return {
            "law": self.name,
            "K_t": seg0.K_t.tolist(),
            "R": None if seg0.R is None else seg0.R.tolist(),
            "R_schedule": self._schedule.to_list(),
            "integral": list(self.integral),
        }


@dataclass(frozen=True)
class AdaptiveSettings:
    """The adaptive law's parameters (checked by :class:`AdaptiveLaw`).

    Attributes
    ----------
    eps : float
        eps of (26), > 0.
    k4_hat0, k5_hat0 : float
        The estimates' starting values, >= 0 and not above ``bound``.
    gamma : GammaSpec
        gamma(t) of (27), (29)-(31): a positive number, a callable or a spec dict.
    r4, r5 : float
        The adaptation rates of (30), (31), > 0.
    bound : float
        The estimates' overflow bound (inf allowed).
    guards : sequence of str
        The guards of :data:`aftc_jsb.loop.equations.GUARDS` (none: the paper's law).
    integral : sequence of str
        The states of the integral action (docs/integral_action.md; none: the paper's law).
    """

    eps: float
    k4_hat0: float
    k5_hat0: float
    gamma: GammaSpec
    r4: float
    r5: float
    bound: float = DEFAULT_BOUND
    guards: Sequence[str] = ()
    integral: Sequence[str] = ()


class AdaptiveLaw(_Flagged):
    """The paper's adaptive fault-tolerant law (23), (26)-(28), (30)-(31).

    ``AdaptiveLaw(K_t, R, AdaptiveSettings(...), R_schedule=..., c_bar=...)``; the settings'
    fields may be given as keywords instead (``AdaptiveLaw(K_t, R, eps=1.0, ...)``).

    u = K1 + K2 + K3 with, for s = ||R K_t x||, K1 = -eps K_t x (26),
    K2 = -(k4_hat**2 / (k4_hat s + gamma(t))) R K_t x (27, erratum 1),
    K3 = -(1/2) k5_hat R K_t x (28); the estimates follow (30)-(31) (errata 2-3),
    integrated by :meth:`advance` exactly for x and gamma held over the frame
    (:func:`aftc_jsb.loop.equations.estimate_step`).

    Overflow: when k4_hat or k5_hat becomes non-finite or exceeds ``bound``, ``advance``
    sets ``diverged`` with a reason; the estimates then freeze (a non-finite update is
    not applied), so ``compute`` keeps returning finite u for finite x. A non-finite u
    is replaced by zeros and also flags the law. ``compute`` raises AftcError only for
    bad input (shapes, non-finite t, gamma(t) not positive and finite).
    """

    name = "adaptive"

    def __init__(
        self,
        K_t: Any,
        R: Any,
        settings: AdaptiveSettings | None = None,
        R_schedule: Sequence[ScheduleEntry] | None = None,
        c_bar: Sequence[float] | None = None,
        **parameters: Any,
    ) -> None:
        cfg = _adaptive_settings(settings, parameters)
        self.eps = positive("eps", cfg.eps)
        self.k4_hat0 = nonnegative("k4_hat0", cfg.k4_hat0)
        self.k5_hat0 = nonnegative("k5_hat0", cfg.k5_hat0)
        self.r4 = positive("r4", cfg.r4)
        self.r5 = positive("r5", cfg.r5)
        self.bound = _bound(cfg.bound, self.k4_hat0, self.k5_hat0)
        self.gamma: GammaFn = gamma_from_spec(cfg.gamma)
        self._gamma_const = self.gamma.value if isinstance(self.gamma, ConstantGamma) else None
        self._schedule = Schedule(K_t, R, R_schedule, need_R=True)
        self._init_integral(cfg.integral)
        self.guards, self._guard_bits, self.c_bar = _guards(cfg.guards, c_bar, self._schedule)
        self._terms = np.zeros((3, self.m))
        self._views = tuple(_read_only_view(self._terms[i]) for i in (TERM_K1, TERM_K2, TERM_K3))
        self.reset()

    # ------------------------------------------------------------------ state

    def reset(self) -> None:
        """Estimates back to k4_hat0, k5_hat0 (projected into the guard's set when the
        projection guard is on); z = 0; first segment; flags and diagnostics cleared."""
        self._k4, self._k5 = self.k4_hat0, self.k5_hat0
        if self._guard_bits & GUARD_PROJECTION:
            assert self.c_bar is not None  # _guards requires c_bar with the projection guard
            g0 = float(self.gamma(0.0))
            self._k4, self._k5 = project_estimates(
                self._k4, self._k5, g0, self.c_bar[0], self.r4, self.r5
            )
        self._t = 0.0
        self._g_t = self._g = self._s = math.nan
        self._schedule.index = 0
        self._terms.fill(0.0)
        self._reset_integral()
        self._init_flags()

    @property
    def k4_hat(self) -> float:
        return self._k4

    @property
    def k5_hat(self) -> float:
        return self._k5

    def snapshot(self) -> LawState:
        return LawState(self._t, self._k4, self._k5)

    # ------------------------------------------------------------------ diagnostics

    @property
    def norm_RKx(self) -> float:
        """||R K_t x|| at the last ``compute`` (nan before the first)."""
        return self._s

    @property
    def gamma_value(self) -> float:
        """gamma(t) at the last evaluation (nan before the first)."""
        return self._g

    @property
    def K1(self) -> np.ndarray:
        """-eps K_t x (26) of the last ``compute`` (read-only view, overwritten each frame)."""
        return self._views[0]

    @property
    def K2(self) -> np.ndarray:
        """-(k4_hat**2 / (k4_hat s + gamma)) R K_t x (27) of the last ``compute`` (read-only)."""
        return self._views[1]

    @property
    def K3(self) -> np.ndarray:
        """-(1/2) k5_hat R K_t x (28) of the last ``compute`` (read-only)."""
        return self._views[2]

    # ------------------------------------------------------------------ per frame

    def _gamma_at(self, t: float) -> float:
        """gamma(t), checked bounded-positive as (27), (29) require; cached per t."""
        if self._gamma_const is not None:
            self._g = self._gamma_const
            return self._g
        if t == self._g_t:
            return self._g
        g = float(self.gamma(t))
        if not (g > 0.0 and math.isfinite(g)):
            raise AftcError(f"gamma({t:.6g}) = {g}: gamma must be positive and finite")
        self._g_t, self._g = t, g
        return g

    def compute(self, t: float, x: np.ndarray, out: np.ndarray) -> np.ndarray:
        """u(t) = K1 + K2 + K3 (23) of xi = [x; z] (x without integrals) into ``out``; K1,
        K2, K3 and norm_RKx kept for logging."""
        self._check_out(out)
        self._check_x(x)
        seg = self._schedule.locate(t)
        g = self._gamma_at(t)
        layer = self._c_bar_now() if self._guard_bits & GUARD_BOUNDARY_LAYER else math.inf
        xi = self._xi_now(x, advance=True)
        k_hat = (self._k4, self._k5)
        s, ok = control_terms(
            LAW_ADAPTIVE, seg.M, xi, self.eps, k_hat, g, (self._terms, out), layer
        )
        self._s = s
        if not ok:
            self._flag(divergence_message(self._k4, self._k5, self.bound))
        return out

    def advance(self, t: float, x: np.ndarray, dt: float, saturated: bool = False) -> None:
        """Integrate (30)-(31) over [t, t + dt), exact for x and gamma held over the frame,
        with ||R K_t xi|| of xi = [x; z(t)]; z's step is completed by the next ``compute``.

        The segment (R, K_t) is the one in force at t; estimates are continuous at
        switches. Frozen (a no-op) once ``diverged`` is set, and with the anti-windup guard
        while ``saturated`` (z held too); the projection guard projects the update below c_bar.
        """
        _check_dt(dt)
        self._advance_integral(dt, held=saturated and bool(self._guard_bits & GUARD_ANTI_WINDUP))
        if self._diverged or (saturated and self._guard_bits & GUARD_ANTI_WINDUP):
            if not self._diverged:
                self._t = t + dt
            return
        self._check_x(x)
        seg = self._schedule.locate(t)
        g = self._gamma_at(t)
        s = norm_rkx(seg.M, self._xi_now(x, advance=False))
        k4, k5 = advance_estimates(self._k4, self._k5, s, self.r4, self.r5, g, dt)
        if self._guard_bits & GUARD_PROJECTION and math.isfinite(k4) and math.isfinite(k5):
            k4, k5 = project_estimates(k4, k5, g, self._c_bar_now(), self.r4, self.r5)
        if not (estimate_ok(k4, self.bound) and estimate_ok(k5, self.bound)):
            self._flag(divergence_message(k4, k5, self.bound))
        # freeze: keep a finite update (it shows the crossing), never a non-finite one
        if math.isfinite(k4):
            self._k4 = k4
        if math.isfinite(k5):
            self._k5 = k5
        self._t = t + dt

    def _c_bar_now(self) -> float:
        """c_bar of the segment in force at the last lookup."""
        return self.c_bar[self._schedule.index] if self.c_bar else math.inf

    # ------------------------------------------------------------------ summary

    def to_dict(self) -> dict[str, Any]:
        seg0 = self._schedule.segments[0]
        assert seg0.R is not None
        return {
            "law": self.name,
            "K_t": seg0.K_t.tolist(),
            "R": seg0.R.tolist(),
            "eps": self.eps,
            "k4_hat0": self.k4_hat0,
            "k5_hat0": self.k5_hat0,
            "gamma": gamma_to_dict(self.gamma),
            "r4": self.r4,
            "r5": self.r5,
            "bound": self.bound if math.isfinite(self.bound) else None,
            "R_schedule": self._schedule.to_list(),
            "guards": list(self.guards),
            "c_bar": list(self.c_bar) if self.c_bar else None,
            "integral": list(self.integral),
        }


def _adaptive_settings(
    settings: AdaptiveSettings | None, parameters: dict[str, Any]
) -> AdaptiveSettings:
    """``settings``, or the settings from the keywords ``parameters`` (not both)."""
    if settings is not None and parameters:
        raise AftcError(f"give AdaptiveSettings or keywords, not both ({', '.join(parameters)})")
    if settings is not None:
        return settings
    try:
        return AdaptiveSettings(**parameters)
    except TypeError as exc:  # a missing or unknown parameter
        raise AftcError(f"AdaptiveLaw: {exc}") from None


def _guards(
    guards: Sequence[str], c_bar: Sequence[float] | None, schedule: Schedule
) -> tuple[tuple[str, ...], int, tuple[float, ...] | None]:
    """Checked guard names, their bits, and c_bar (one positive value per segment)."""
    unknown = [g for g in guards if g not in GUARDS]
    if unknown:
        raise AftcError(f"unknown guard(s) {', '.join(unknown)} (known: {', '.join(GUARDS)})")
    bits = guard_bits(tuple(guards))
    if bits & (GUARD_PROJECTION | GUARD_BOUNDARY_LAYER):
        if c_bar is None or len(c_bar) != len(schedule.segments):
            raise AftcError(
                f"the projection and boundary-layer guards need c_bar for each of the "
                f"{len(schedule.segments)} segments"
            )
        for v in c_bar:
            positive("c_bar", v)
    return tuple(guards), bits, None if c_bar is None else tuple(float(v) for v in c_bar)


def _integral_states(integral: Sequence[str], width: int) -> tuple[str, ...]:
    """Checked integrated states: distinct STATE_NAMES, with a gain of N_STATES + q columns."""
    if isinstance(integral, str):
        integral = (integral,)
    names = tuple(integral)
    bad = [s for s in names if s not in STATE_NAMES]
    if bad or len(set(names)) != len(names):
        raise AftcError(
            f"integral must name distinct states of {', '.join(STATE_NAMES)}, got {list(names)}"
        )
    if names and width != len(STATE_NAMES) + len(names):
        raise AftcError(
            f"K_t must have {len(STATE_NAMES)} + {len(names)} columns (x and the integrals of "
            f"{', '.join(names)}), got {width}"
        )
    return names


def _bound(bound: Any, *starts: float) -> float:
    """The overflow bound: > 0 (inf allowed) and not below a starting estimate."""
    real = isinstance(bound, numbers.Real) and not isinstance(bound, bool)
    value = float(bound) if real else math.nan  # nan: refused below, as a nan bound is
    if not value > 0:
        raise AftcError(f"bound must be > 0 (inf allowed), got {bound!r}")
    for name, k0 in zip(("k4_hat0", "k5_hat0"), starts, strict=True):
        if k0 > value:
            raise AftcError(f"{name} = {k0} exceeds bound = {value}")
    return value


def _read_only_view(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.flags.writeable = False
    return v


def _check_dt(dt: float) -> None:
    if not (dt > 0.0 and math.isfinite(dt)):
        raise AftcError(f"dt must be positive and finite, got {dt}")
