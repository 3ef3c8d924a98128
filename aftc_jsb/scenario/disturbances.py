"""Disturbances of paper eq. 18: matched uncertainty ``B G(x)``, bounded ``B F w(t)``, and wind.

``G(x)`` (eq. 16) and ``w(t)`` are safe arithmetic expressions, parsed against a whitelist
and compiled once by :mod:`aftc_jsb.scenario.expression`, whose one evaluator (and its
IEEE semantics: NaN and inf propagate, nothing raises) the per-frame kernel shares. Both
enter through the input channels (they are matched: ``B (G + F w)``, ``B_w = B F``), after
the fault layer, in the inputs' paper units. Wind (steady, 1-cosine gust, Dryden
turbulence) acts on the 6-DOF only; the linear reference has no wind model.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aftc_jsb.errors import AftcError
from aftc_jsb.scenario.expression import (
    STATE_VARIABLES,
    T_SLOT,
    Expression,
    eval_G_packed,
    pack_expressions,
)
from aftc_jsb.validate import finite, nonnegative, positive

__all__ = ["STATE_VARIABLES", "Expression", "MatchedDisturbance", "Wind"]

KT_TO_FPS = 1.6878098571011957
TURBULENCE_SPEED = "atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"


@dataclass(frozen=True)
class MatchedDisturbance:
    """``G(x)`` (paper eq. 16, m components over x1..x5 and t) plus ``F w(t)``."""

    G: tuple[Expression, ...] = ()
    F: tuple[tuple[float, ...], ...] = ()
    w: tuple[Expression, ...] = ()
    _G_packed: np.ndarray = field(init=False, repr=False, compare=False)
    _w_packed: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_G_packed", pack_expressions(self.G))
        object.__setattr__(self, "_w_packed", pack_expressions(self.w))

    @classmethod
    def build(
        cls,
        m: int,
        G: Sequence[str] | None,
        F: Sequence[Sequence[float]] | None,
        w: Sequence[str] | None,
        where: str = "disturbances",
    ) -> MatchedDisturbance:
        """Parse and shape-check the expressions for ``m`` inputs."""
        g = tuple(
            Expression.parse(s, STATE_VARIABLES, f"{where}.G[{i}]") for i, s in enumerate(G or ())
        )
        if g and len(g) != m:
            raise AftcError(f"{where}.G needs {m} components (one per input), got {len(g)}")
        ws = tuple(Expression.parse(s, ("t",), f"{where}.w[{i}]") for i, s in enumerate(w or ()))
        f = tuple(tuple(finite(f"{where}.F[{i}]", v) for v in row) for i, row in enumerate(F or ()))
        if ws and (len(f) != m or any(len(row) != len(ws) for row in f)):
            raise AftcError(f"{where}.F must be {m} x {len(ws)} to match w, got {f}")
        if f and not ws:
            raise AftcError(f"{where}.F given without w")
        return cls(g, f, ws)

    @property
    def active(self) -> bool:
        """Whether any matched term is set."""
        return bool(self.G or self.w)

    def evaluate(self, t: float, x: np.ndarray, out: np.ndarray) -> np.ndarray:
        """``G(x) + F w(t)`` (eq. 18, matched) into ``out`` (input units)."""
        out[:] = 0.0
        if self.G:
            g = np.empty(len(self.G))
            eval_G_packed(self._G_packed, np.asarray(x, dtype=np.float64), float(t), g)
            out[: len(g)] = g
        if self.w:
            wv = np.empty(len(self.w))
            eval_G_packed(self._w_packed, np.zeros(T_SLOT), float(t), wv)
            ws = wv.tolist()  # Python floats: 0 * inf is NaN without a numpy warning
            for j, row in enumerate(self.F):
                out[j] += sum(a * b for a, b in zip(row, ws, strict=True))
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "G": [g.source for g in self.G],
            "F": [list(r) for r in self.F],
            "w": [w.source for w in self.w],
        }


@dataclass(frozen=True)
class Wind:
    """Wind on the 6-DOF: steady (from a direction), a 1-cosine gust, Dryden turbulence."""

    steady_kt: float = 0.0
    steady_from_deg: float = 0.0
    gust_kt: float = 0.0
    gust_start_s: float = 0.0
    gust_duration_s: float = 2.0
    gust_direction: tuple[float, float, float] = (0.0, 0.0, 1.0)  # body x, y, z (z: down)
    turbulence_severity: int = 0
    turbulence_windspeed_20ft_kt: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("steady_kt", "gust_kt", "turbulence_windspeed_20ft_kt"):
            nonnegative(f"disturbances.wind.{name}", getattr(self, name))
        if not 0 <= self.turbulence_severity <= 7:
            raise AftcError("disturbances.wind.turbulence_severity must be 0..7 (MIL-F-8785C)")
        positive("disturbances.wind.gust_duration_s", self.gust_duration_s)

    @property
    def active(self) -> bool:
        """Whether any wind is set."""
        return bool(self.steady_kt or self.gust_kt or self.turbulence_severity)

    def jsbsim_settings(self) -> dict[str, float]:
        """Initial JSBSim atmosphere properties (steady wind and turbulence)."""
        kt = KT_TO_FPS
        settings: dict[str, float] = {}
        if self.steady_kt:
            to = math.radians(self.steady_from_deg + 180.0)
            settings["atmosphere/wind-north-fps"] = self.steady_kt * kt * math.cos(to)
            settings["atmosphere/wind-east-fps"] = self.steady_kt * kt * math.sin(to)
        if self.turbulence_severity:
            settings.update(
                {
                    "atmosphere/turb-type": 3.0,
                    TURBULENCE_SPEED: self.turbulence_windspeed_20ft_kt * kt,
                    "atmosphere/turbulence/milspec/severity": float(self.turbulence_severity),
                    "atmosphere/randomseed": float(self.seed),
                }
            )
        return settings

    def gust_settings(self) -> dict[str, float]:
        """JSBSim cosine-gust properties, written at the gust start."""
        kt = KT_TO_FPS
        x, y, z = self.gust_direction
        third = self.gust_duration_s / 3.0
        return {
            "atmosphere/cosine-gust/startup-duration-sec": third,
            "atmosphere/cosine-gust/steady-duration-sec": third,
            "atmosphere/cosine-gust/end-duration-sec": third,
            "atmosphere/cosine-gust/magnitude-ft_sec": self.gust_kt * kt,
            "atmosphere/cosine-gust/frame": 1.0,
            "atmosphere/cosine-gust/X-velocity-ft_sec": x,
            "atmosphere/cosine-gust/Y-velocity-ft_sec": y,
            "atmosphere/cosine-gust/Z-velocity-ft_sec": z,
            "atmosphere/cosine-gust/start": 1.0,
        }
