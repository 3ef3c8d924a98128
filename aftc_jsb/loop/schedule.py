"""Piecewise-constant (R, K_t) in time: the R switch of section 4 (docs/errata.md, item 8).

A segment applies to every frame with ``t >= t_switch``; its gain stack ``M`` (2, m, n)
holds K_t and R K_t (:mod:`aftc_jsb.loop.equations`).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from aftc_jsb.errors import AftcError
from aftc_jsb.loop.equations import GAIN_K, GAIN_RK
from aftc_jsb.validate import finite, matrix


def _gain(name: str, value: Any, m: int | None, n: int | None) -> np.ndarray:
    K = matrix(name, value)
    if (m is not None and K.shape[0] != m) or (n is not None and K.shape[1] != n):
        raise AftcError(f"{name} must be {m}x{n}, got {K.shape[0]}x{K.shape[1]}")
    return K


def _weight(name: str, value: Any, m: int) -> np.ndarray:
    """R of (19)-(21): m x m, symmetric, positive definite."""
    R = matrix(name, value)
    if R.shape != (m, m):
        raise AftcError(f"{name} must be {m}x{m} to match K_t, got {R.shape[0]}x{R.shape[1]}")
    scale = float(np.max(np.abs(R)))
    if not np.allclose(R, R.T, rtol=1e-10, atol=1e-12 * scale):
        raise AftcError(f"{name} must be symmetric")
    with np.errstate(all="ignore"):
        smallest = float(np.linalg.eigvalsh(0.5 * R + 0.5 * R.T)[0])
    if not smallest > 0.0:  # NaN (overflow) is refused too
        raise AftcError(f"{name} must be positive definite")
    return R


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    a.flags.writeable = False
    return a


ScheduleEntry = tuple[float, Any, Any]
"""(t_switch, R, K_t): from t_switch on, use R and K_t (K_t None: keep the previous one)."""


@dataclass(frozen=True)
class Segment:
    """One (R, K_t) in force from ``t_switch`` on."""

    t_switch: float
    R: np.ndarray | None
    K_t: np.ndarray
    M: np.ndarray  # the gain stack (2, m, n): K_t and R K_t (zero when R is None)


class Schedule:
    """Piecewise-constant (R, K_t) in time; lookup is O(1) for increasing t."""

    def __init__(
        self,
        K_t: Any,
        R: Any | None,
        entries: Sequence[ScheduleEntry] | None,
        need_R: bool,
    ) -> None:
        K0 = _gain("K_t", K_t, None, None)
        m, n = K0.shape
        R0 = _weight("R", R, m) if (R is not None or need_R) else None
        segs = [self._segment(-math.inf, R0, K0)]
        if entries is not None:
            if isinstance(entries, (str, bytes)) or not isinstance(entries, Sequence):
                raise AftcError("R_schedule must be a list of (t_switch, R, K_t)")
            for i, entry in enumerate(entries):
                where = f"R_schedule[{i}]"
                if not isinstance(entry, Sequence) or len(entry) != 3:
                    raise AftcError(f"{where} must be (t_switch, R, K_t)")
                ts = finite(f"{where} t_switch", entry[0])
                if ts <= segs[-1].t_switch:
                    raise AftcError(f"{where} t_switch must increase strictly, got {ts}")
                Ri = (
                    _weight(f"{where} R", entry[1], m) if (entry[1] is not None or need_R) else None
                )
                Ki = segs[-1].K_t if entry[2] is None else _gain(f"{where} K_t", entry[2], m, n)
                segs.append(self._segment(ts, Ri, Ki))
        self.segments: tuple[Segment, ...] = tuple(segs)
        self.times: list[float] = [s.t_switch for s in segs]
        self.m, self.n = m, n
        self.index = 0

    @staticmethod
    def _segment(ts: float, R: np.ndarray | None, K: np.ndarray) -> Segment:
        M = np.zeros((2, *K.shape))
        M[GAIN_K] = K
        if R is not None:
            M[GAIN_RK] = R @ K
        return Segment(ts, None if R is None else _frozen(R), _frozen(K), _frozen(M))

    def locate(self, t: float) -> Segment:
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

    def gain_table(self) -> np.ndarray:
        """Every segment's gain stack, (segments, 2, m, n), for the compiled frame."""
        return np.ascontiguousarray(np.stack([seg.M for seg in self.segments]))

    def frame_segments(self, t: np.ndarray) -> np.ndarray:
        """The segment in force at each time of ``t`` (int64, for the compiled frame)."""
        return np.searchsorted(self.times[1:], t, side="right").astype(np.int64)

    def to_list(self) -> list[dict[str, Any]]:
        """The switches (the segments after the first), JSON-ready."""
        return [
            {
                "t_switch": s.t_switch,
                "R": None if s.R is None else s.R.tolist(),
                "K_t": s.K_t.tolist(),
            }
            for s in self.segments[1:]
        ]
