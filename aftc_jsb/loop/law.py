"""Control laws on one interface, evaluated once per 120 Hz frame.

The per-frame path is ``compute(t, x, out)`` (writes u into ``out``) followed by
``advance(t, x, dt)`` (integrates the law's own states over ``[t, t + dt)``).
Neither allocates arrays: every vector lives in a buffer made at construction.

Laws:

- :class:`AdaptiveLaw`, the paper's (23) with (26)-(28) and adaptation (30)-(31),
  NOTES.md errata 1-3 applied;
- :class:`LqrLaw`, the fixed baseline ``u = -K_t x``;
- :class:`NoControl`, ``u = 0``.

An R schedule ``[(t_switch, R, K_t), ...]`` switches R and K_t at given times
(NOTES.md item 8: K_t kept, or re-learned for the new R, as the caller supplies).
A segment applies to every frame with ``t >= t_switch``.
"""

from __future__ import annotations

import math
import numbers
from abc import ABC, abstractmethod
from bisect import bisect_right
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from aftc_jsb.errors import AftcError

GammaFn = Callable[[float], float]
"""gamma(t) of (27), (29)-(31): a bounded positive function of time."""

GammaSpec = float | int | Mapping[str, Any] | GammaFn

DEFAULT_BOUND = 1e9
"""Default overflow bound on k4_hat and k5_hat."""

_SERIES_BELOW = 1e-6
"""Below this r*gamma*dt the factor (1 - e^-a)/a uses its series expansion."""


# --------------------------------------------------------------------------- gamma(t)


class ConstantGamma:
    """gamma(t) = value (the paper's section-4 choice, 0.02)."""

    __slots__ = ("value",)

    def __init__(self, value: float) -> None:
        self.value = _positive("gamma value", value)

    def __call__(self, t: float) -> float:
        return self.value

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "constant", "value": self.value}

    def __repr__(self) -> str:
        return f"ConstantGamma({self.value!r})"


class ExpGamma:
    """gamma(t) = value * exp(-rate * t): integrable for rate > 0, as (29) asks.

    It underflows to 0 for rate * t beyond about 745, which the law refuses.
    """

    __slots__ = ("value", "rate")

    def __init__(self, value: float, rate: float) -> None:
        self.value = _positive("gamma value", value)
        self.rate = _nonnegative("gamma rate", rate)

    def __call__(self, t: float) -> float:
        return self.value * math.exp(-self.rate * t)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "exp", "value": self.value, "rate": self.rate}

    def __repr__(self) -> str:
        return f"ExpGamma({self.value!r}, {self.rate!r})"


_GAMMA_KEYS = {"constant": {"kind", "value"}, "exp": {"kind", "value", "rate"}}


def gamma_from_spec(spec: GammaSpec) -> GammaFn:
    """Build gamma(t) of (29) from a number, a dict, or a callable.

    ``0.02`` or ``{"kind": "constant", "value": 0.02}``: constant;
    ``{"kind": "exp", "value": a, "rate": b}``: ``a exp(-b t)``;
    a callable ``t -> float`` is returned as is (checked when evaluated).
    """
    if isinstance(spec, bool):
        raise AftcError(f"gamma must be a number, a dict or a callable, got {spec!r}")
    if isinstance(spec, numbers.Real):
        return ConstantGamma(float(spec))
    if isinstance(spec, Mapping):
        kind = spec.get("kind")
        if kind not in _GAMMA_KEYS:
            raise AftcError(
                f"gamma kind must be one of {sorted(_GAMMA_KEYS)} (parse expressions "
                f"elsewhere and pass the callable), got {kind!r}"
            )
        keys = set(spec)
        if keys != _GAMMA_KEYS[kind]:
            raise AftcError(
                f"gamma {kind!r} needs keys {sorted(_GAMMA_KEYS[kind])}, got {sorted(keys)}"
            )
        if kind == "constant":
            return ConstantGamma(spec["value"])
        return ExpGamma(spec["value"], spec["rate"])
    if callable(spec):
        return spec
    raise AftcError(f"gamma must be a number, a dict or a callable, got {type(spec).__name__}")


def _gamma_to_dict(gamma: GammaFn) -> dict[str, Any]:
    to_dict = getattr(gamma, "to_dict", None)
    if callable(to_dict):
        return dict(to_dict())
    return {"kind": "callable", "repr": repr(gamma)}


# --------------------------------------------------------------------------- validation


def _finite(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise AftcError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise AftcError(f"{name} must be finite, got {v}")
    return v


def _positive(name: str, value: Any) -> float:
    v = _finite(name, value)
    if v <= 0.0:
        raise AftcError(f"{name} must be > 0, got {v}")
    return v


def _nonnegative(name: str, value: Any) -> float:
    v = _finite(name, value)
    if v < 0.0:
        raise AftcError(f"{name} must be >= 0, got {v}")
    return v


def _matrix(name: str, value: Any) -> np.ndarray:
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise AftcError(f"{name} must be a real matrix: {e}") from None
    if a.ndim != 2 or a.size == 0:
        raise AftcError(f"{name} must be a non-empty 2-D matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise AftcError(f"{name} must be finite")
    return a


def _gain(name: str, value: Any, m: int | None, n: int | None) -> np.ndarray:
    K = _matrix(name, value)
    if (m is not None and K.shape[0] != m) or (n is not None and K.shape[1] != n):
        raise AftcError(f"{name} must be {m}x{n}, got {K.shape[0]}x{K.shape[1]}")
    return K


def _weight(name: str, value: Any, m: int) -> np.ndarray:
    """R of (19)-(21): m x m, symmetric, positive definite."""
    R = _matrix(name, value)
    if R.shape != (m, m):
        raise AftcError(f"{name} must be {m}x{m} to match K_t, got {R.shape[0]}x{R.shape[1]}")
    scale = float(np.max(np.abs(R)))
    if not np.allclose(R, R.T, rtol=1e-10, atol=1e-12 * scale):
        raise AftcError(f"{name} must be symmetric")
    if float(np.linalg.eigvalsh(0.5 * (R + R.T))[0]) <= 0.0:
        raise AftcError(f"{name} must be positive definite")
    return R


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    a.flags.writeable = False
    return a


def _read_only_view(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.flags.writeable = False
    return v


ScheduleEntry = tuple[float, Any, Any]
"""(t_switch, R, K_t): from t_switch on, use R and K_t (K_t None: keep the previous one)."""


@dataclass(frozen=True)
class _Segment:
    t_switch: float
    R: np.ndarray | None
    K_t: np.ndarray
    M: np.ndarray  # what the frame multiplies x by: [K_t; R K_t] (adaptive) or K_t (LQR)


class _Schedule:
    """Piecewise-constant (R, K_t) in time; lookup is O(1) for increasing t."""

    def __init__(
        self,
        K_t: Any,
        R: Any | None,
        entries: Sequence[ScheduleEntry] | None,
        stack: bool,
        need_R: bool,
    ) -> None:
        K0 = _gain("K_t", K_t, None, None)
        m, n = K0.shape
        R0 = _weight("R", R, m) if (R is not None or need_R) else None
        segs = [self._segment(-math.inf, R0, K0, stack)]
        if entries is not None:
            if isinstance(entries, (str, bytes)) or not isinstance(entries, Sequence):
                raise AftcError("R_schedule must be a list of (t_switch, R, K_t)")
            for i, entry in enumerate(entries):
                where = f"R_schedule[{i}]"
                if not isinstance(entry, Sequence) or len(entry) != 3:
                    raise AftcError(f"{where} must be (t_switch, R, K_t)")
                ts = _finite(f"{where} t_switch", entry[0])
                if ts <= segs[-1].t_switch:
                    raise AftcError(f"{where} t_switch must increase strictly, got {ts}")
                Ri = (
                    _weight(f"{where} R", entry[1], m) if (entry[1] is not None or need_R) else None
                )
                Ki = segs[-1].K_t if entry[2] is None else _gain(f"{where} K_t", entry[2], m, n)
                segs.append(self._segment(ts, Ri, Ki, stack))
        self.segments: tuple[_Segment, ...] = tuple(segs)
        self.times: list[float] = [s.t_switch for s in segs]
        self.m, self.n = m, n
        self.index = 0

    @staticmethod
    def _segment(ts: float, R: np.ndarray | None, K: np.ndarray, stack: bool) -> _Segment:
        M = np.vstack((K, R @ K)) if (stack and R is not None) else K
        return _Segment(ts, None if R is None else _frozen(R), _frozen(K), _frozen(M))

    def locate(self, t: float) -> _Segment:
        """The segment in force at t (the last one with t_switch <= t)."""
        i, times = self.index, self.times
        if t >= times[i]:
            last = len(times) - 1
            while i < last and t >= times[i + 1]:
                i += 1
        elif t < times[i]:
            i = bisect_right(times, t) - 1
        else:
            raise AftcError(f"t must be a finite time, got {t}")
        self.index = i
        return self.segments[i]

    def to_list(self) -> list[dict[str, Any]]:
        return [
            {
                "t_switch": s.t_switch,
                "R": None if s.R is None else s.R.tolist(),
                "K_t": s.K_t.tolist(),
            }
            for s in self.segments[1:]
        ]


# --------------------------------------------------------------------------- interface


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
        if out.shape != (self.m,):
            raise AftcError(f"out must have shape ({self.m},), got {out.shape}")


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
    """Shared divergence flag and schedule plumbing."""

    _schedule: _Schedule

    def _init_flags(self) -> None:
        self._diverged = False
        self._reason = ""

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

    def _nonfinite_u(self, t: float, out: np.ndarray) -> np.ndarray:
        """A non-finite u is never returned: zeros instead, and the law is flagged."""
        out.fill(0.0)
        self._flag(f"non-finite control u at t = {t:.6g} s (non-finite or overflowing x)")
        return out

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
    ) -> None:
        self._schedule = _Schedule(K_t, R, R_schedule, stack=False, need_R=False)
        self.m, self.n = self._schedule.m, self._schedule.n
        self.reset()

    def reset(self) -> None:
        """Back to the first segment; clear the flag."""
        self._schedule.index = 0
        self._init_flags()

    def compute(self, t: float, x: np.ndarray, out: np.ndarray) -> np.ndarray:
        """u = -K_t x with the K_t in force at t."""
        self._check_out(out)
        seg = self._schedule.locate(t)
        try:
            np.dot(seg.M, x, out=out)
        except (ValueError, TypeError) as e:
            raise AftcError(f"x must be a float64 vector of length {self.n}: {e}") from None
        np.negative(out, out=out)
        if not math.isfinite(np.dot(out, out)):  # also catches |u| > 1e154
            return self._nonfinite_u(t, out)
        return out

    def to_dict(self) -> dict[str, Any]:
        seg0 = self._schedule.segments[0]
        return {
            "law": self.name,
            "K_t": seg0.K_t.tolist(),
            "R": None if seg0.R is None else seg0.R.tolist(),
            "R_schedule": self._schedule.to_list(),
        }


class AdaptiveLaw(_Flagged):
    """The paper's adaptive fault-tolerant law (23), (26)-(28), (30)-(31).

    u = K1 + K2 + K3 with, for s = ||R K_t x||,

    - K1 = -eps K_t x                                   (26)
    - K2 = -(k4_hat**2 / (k4_hat s + gamma(t))) R K_t x (27, NOTES.md erratum 1)
    - K3 = -(1/2) k5_hat R K_t x                        (28)

    and the estimates follow (30)-(31) (NOTES.md erratum 3: laws of the estimates)

    - d k4_hat/dt = -r4 gamma(t) k4_hat + 2 r4 s
    - d k5_hat/dt = -r5 gamma(t) k5_hat + r5 s**2      (NOTES.md erratum 2)

    integrated by :meth:`advance` exactly for x and gamma held over the frame.

    Overflow: when k4_hat or k5_hat becomes non-finite or exceeds ``bound``,
    ``advance`` sets ``diverged`` with a reason, so the flag is up before the next
    ``compute``; the estimates then freeze (a non-finite update is not applied),
    so ``compute`` keeps returning finite u for finite x. A non-finite u (from a
    non-finite or overflowing x) is replaced by zeros and also flags the law.
    ``compute`` never raises for divergence; it raises AftcError only for bad
    input (shapes, non-finite t, gamma(t) not positive and finite).
    """

    name = "adaptive"

    def __init__(
        self,
        K_t: Any,
        R: Any,
        eps: float,
        k4_hat0: float,
        k5_hat0: float,
        gamma: GammaSpec,
        r4: float,
        r5: float,
        R_schedule: Sequence[ScheduleEntry] | None = None,
        bound: float = DEFAULT_BOUND,
    ) -> None:
        self.eps = _positive("eps", eps)
        self.k4_hat0 = _nonnegative("k4_hat0", k4_hat0)
        self.k5_hat0 = _nonnegative("k5_hat0", k5_hat0)
        self.r4 = _positive("r4", r4)
        self.r5 = _positive("r5", r5)
        if isinstance(bound, bool) or not isinstance(bound, numbers.Real) or not bound > 0:
            raise AftcError(f"bound must be > 0 (inf allowed), got {bound!r}")
        self.bound = float(bound)
        for name, k0 in (("k4_hat0", self.k4_hat0), ("k5_hat0", self.k5_hat0)):
            if k0 > self.bound:
                raise AftcError(f"{name} = {k0} exceeds bound = {self.bound}")
        self.gamma: GammaFn = gamma_from_spec(gamma)
        self._gamma_const = self.gamma.value if isinstance(self.gamma, ConstantGamma) else None
        self._schedule = _Schedule(K_t, R, R_schedule, stack=True, need_R=True)
        m = self.m = self._schedule.m
        self.n = self._schedule.n
        # buffers: [K_t x; R K_t x] from one mat-vec, for compute and for advance
        self._kx_rkx = np.zeros(2 * m)
        self._kx, self._rkx = self._kx_rkx[:m], self._kx_rkx[m:]
        self._adv = np.zeros(2 * m)
        self._adv_rkx = self._adv[m:]
        self._K1, self._K2, self._K3 = np.zeros(m), np.zeros(m), np.zeros(m)
        self._K1_view = _read_only_view(self._K1)
        self._K2_view = _read_only_view(self._K2)
        self._K3_view = _read_only_view(self._K3)
        self.reset()

    # ------------------------------------------------------------------ state

    def reset(self) -> None:
        """Estimates back to k4_hat0, k5_hat0; first segment; flags and diagnostics cleared."""
        self._k4 = self.k4_hat0
        self._k5 = self.k5_hat0
        self._t = 0.0
        self._g_t = math.nan  # time of the cached gamma value
        self._g = math.nan
        self._s = math.nan
        self._schedule.index = 0
        self._kx_rkx.fill(0.0)
        self._K1.fill(0.0)
        self._K2.fill(0.0)
        self._K3.fill(0.0)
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
        return self._K1_view

    @property
    def K2(self) -> np.ndarray:
        """-(k4_hat**2 / (k4_hat s + gamma)) R K_t x (27) of the last ``compute`` (read-only)."""
        return self._K2_view

    @property
    def K3(self) -> np.ndarray:
        """-(1/2) k5_hat R K_t x (28) of the last ``compute`` (read-only)."""
        return self._K3_view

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
        """u(t) = K1 + K2 + K3 (23) into ``out``; K1, K2, K3 and norm_RKx kept for logging."""
        self._check_out(out)
        seg = self._schedule.locate(t)
        g = self._gamma_at(t)
        try:
            np.dot(seg.M, x, out=self._kx_rkx)  # [K_t x; R K_t x] in one mat-vec
        except (ValueError, TypeError) as e:
            raise AftcError(f"x must be a float64 vector of length {self.n}: {e}") from None
        rkx = self._rkx
        s = math.sqrt(np.dot(rkx, rkx))
        self._s = s
        k4 = self._k4
        # (27) with erratum 1: k4_hat**2 in the numerator (the proof, (39)-(40), needs it).
        # k4_hat >= 0 and gamma > 0, so the denominator is >= gamma > 0.
        c2 = -(k4 * k4) / (k4 * s + g)
        np.multiply(self._kx, -self.eps, out=self._K1)  # (26)
        np.multiply(rkx, c2, out=self._K2)  # (27)
        np.multiply(rkx, -0.5 * self._k5, out=self._K3)  # (28)
        np.add(self._K1, self._K2, out=out)
        np.add(out, self._K3, out=out)  # (23)
        if not math.isfinite(np.dot(out, out)):  # also catches |u| > 1e154
            return self._nonfinite_u(t, out)
        return out

    def advance(self, t: float, x: np.ndarray, dt: float) -> None:
        """Integrate (30)-(31) over [t, t + dt): exact for x and gamma held over the frame.

        With s = ||R K_t x|| and g = gamma(t) fixed, each law is linear,
        ``dk/dt = -r g k + c`` (c = 2 r4 s for k4_hat, r5 s**2 for k5_hat), so
        ``k(t + dt) = k e^{-a} + c dt (1 - e^{-a}) / a`` with a = r g dt, i.e.
        ``k e^{-r g dt} + (c / (r g)) (1 - e^{-r g dt})``; (1 - e^{-a}) / a uses
        its series below a = 1e-6, so a tiny g dt cannot blow up. The segment
        (R, K_t) is the one in force at t; estimates are continuous at switches.
        Frozen (a no-op) once ``diverged`` is set.
        """
        _check_dt(dt)
        if self._diverged:
            return
        seg = self._schedule.locate(t)
        g = self._gamma_at(t)
        try:
            np.dot(seg.M, x, out=self._adv)
        except (ValueError, TypeError) as e:
            raise AftcError(f"x must be a float64 vector of length {self.n}: {e}") from None
        rkx = self._adv_rkx
        s2 = float(np.dot(rkx, rkx))
        s = math.sqrt(s2)
        a4 = self.r4 * g * dt
        a5 = self.r5 * g * dt
        # (30), erratum 3: the law of the estimate k4_hat (the paper writes dk4/dt)
        k4 = self._k4 * math.exp(-a4) + 2.0 * self.r4 * s * dt * _one_minus_exp_over(a4)
        # (31), errata 2-3: r5 ||R K_t x||**2 ((33)'s 2 r5 ||R K_t x|| is a misprint)
        k5 = self._k5 * math.exp(-a5) + self.r5 * s2 * dt * _one_minus_exp_over(a5)
        t1 = t + dt
        bad4 = not (math.isfinite(k4) and k4 <= self.bound)
        bad5 = not (math.isfinite(k5) and k5 <= self.bound)
        if bad4 or bad5:
            what = "; ".join(
                f"{name} " + (f"exceeded {self.bound:.3g}" if math.isfinite(v) else f"became {v}")
                for name, v, bad in (("k4_hat", k4, bad4), ("k5_hat", k5, bad5))
                if bad
            )
            self._flag(f"{what} at t = {t1:.6g} s (||R K_t x|| = {s:.3g})")
            # freeze: keep a finite update (it shows the crossing), never a non-finite one
            if math.isfinite(k4):
                self._k4 = k4
            if math.isfinite(k5):
                self._k5 = k5
        else:
            self._k4, self._k5 = k4, k5
        self._t = t1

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
            "gamma": _gamma_to_dict(self.gamma),
            "r4": self.r4,
            "r5": self.r5,
            "bound": self.bound if math.isfinite(self.bound) else None,
            "R_schedule": self._schedule.to_list(),
        }


def _check_dt(dt: float) -> None:
    if not (dt > 0.0 and math.isfinite(dt)):
        raise AftcError(f"dt must be positive and finite, got {dt}")


def _one_minus_exp_over(a: float) -> float:
    """(1 - e^{-a}) / a for a >= 0, with its series near 0 (no division blow-up)."""
    if a < _SERIES_BELOW:
        return 1.0 - 0.5 * a + a * a / 6.0
    return -math.expm1(-a) / a
