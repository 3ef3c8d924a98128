"""Disturbances of paper eq. 18: matched uncertainty ``B G(x)``, bounded ``B F w(t)``, and wind.

``G(x)`` and ``w(t)`` are safe arithmetic expressions: parsed with :mod:`ast`
against a whitelist (numbers, ``x1..x5``, ``t``, ``+ - * / **``, a few math
functions) and compiled once; nothing else is ever evaluated. Both enter
through the input channels (they are matched: ``B (G + F w)``), after the
fault layer, in the inputs' paper units. Wind (steady, 1-cosine gust, Dryden
turbulence) acts on the 6-DOF only; the linear reference has no wind model.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aftc_jsb.errors import AftcError

_FUNCTIONS: dict[str, Callable[..., float]] = {
    "sin": math.sin,
    "cos": math.cos,
    "tan": math.tan,
    "exp": math.exp,
    "sqrt": math.sqrt,
    "abs": abs,
    "tanh": math.tanh,
    "atan": math.atan,
    "min": min,
    "max": max,
    "sign": lambda v: math.copysign(1.0, v) if v else 0.0,
}
_CONSTANTS = {"pi": math.pi, "e": math.e}
_ALLOWED_NODES = (
    ast.Expression,
    ast.BinOp,
    ast.UnaryOp,
    ast.Constant,
    ast.Name,
    ast.Load,
    ast.Call,
    ast.Add,
    ast.Sub,
    ast.Mult,
    ast.Div,
    ast.Pow,
    ast.USub,
    ast.UAdd,
)


@dataclass(frozen=True)
class Expression:
    """A validated arithmetic expression over ``variables``; call it with their values."""

    source: str
    variables: tuple[str, ...]
    _fn: Callable[..., float] = field(repr=False, compare=False, default=None)  # type: ignore

    @classmethod
    def parse(cls, source: str, variables: Sequence[str], where: str) -> Expression:
        """Parse ``source`` or raise AftcError naming ``where`` and the offending part."""
        if not isinstance(source, str | int | float) or isinstance(source, bool):
            raise AftcError(f"{where}: expected an expression string, got {type(source).__name__}")
        text = str(source)
        try:
            tree = ast.parse(text, mode="eval")
        except SyntaxError:
            raise AftcError(f"{where}: {text!r} is not an arithmetic expression") from None
        _validate(tree, set(variables), where, text)
        expr = cls(text, tuple(variables), _compile_lambda(tree, variables, where))
        expr._probe(where)
        return expr

    def __call__(self, *values: float) -> float:
        return self._fn(*values)

    def _probe(self, where: str) -> None:
        try:
            float(self._fn(*([0.1] * len(self.variables))))
        except (ArithmeticError, ValueError, TypeError) as exc:
            raise AftcError(f"{where}: {self.source!r} cannot be evaluated: {exc}") from None


def _compile_lambda(
    tree: ast.Expression, variables: Sequence[str], where: str
) -> Callable[..., float]:
    """``lambda x1, ..., t: <expr>`` built as an AST from the validated tree (no source text)."""
    args = ast.arguments(
        posonlyargs=[],
        args=[ast.arg(arg=v) for v in variables],
        kwonlyargs=[],
        kw_defaults=[],
        defaults=[],
    )
    lam = ast.Expression(body=ast.Lambda(args=args, body=tree.body))
    ast.fix_missing_locations(lam)
    scope = {"__builtins__": {}, **_FUNCTIONS, **_CONSTANTS}
    return eval(compile(lam, f"<{where}>", "eval"), scope)  # noqa: S307 (whitelisted AST only)


def _validate(tree: ast.AST, variables: set[str], where: str, text: str) -> None:
    for node in ast.walk(tree):
        if not isinstance(node, _ALLOWED_NODES):
            raise AftcError(f"{where}: {text!r} uses {type(node).__name__}, not allowed")
        if isinstance(node, ast.Constant) and not isinstance(node.value, int | float):
            raise AftcError(f"{where}: {text!r} has a non-numeric constant")
        if isinstance(node, ast.Constant) and isinstance(node.value, bool):
            raise AftcError(f"{where}: {text!r} has a boolean constant")
        if isinstance(node, ast.Name) and node.id not in variables | set(_FUNCTIONS) | set(
            _CONSTANTS
        ):
            raise AftcError(
                f"{where}: unknown name '{node.id}' in {text!r} (allowed: "
                f"{', '.join(sorted(variables))}, {', '.join(sorted(_FUNCTIONS))}, pi, e)"
            )
        if isinstance(node, ast.Call) and not (
            isinstance(node.func, ast.Name) and node.func.id in _FUNCTIONS and not node.keywords
        ):
            raise AftcError(f"{where}: {text!r} calls something that is not an allowed function")


STATE_VARIABLES = ("x1", "x2", "x3", "x4", "x5", "t")
KT_TO_FPS = 1.6878098571011957
TURBULENCE_SPEED = "atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"


@dataclass(frozen=True)
class MatchedDisturbance:
    """``G(x)`` (paper eq. 16, m components over x1..x5 and t) plus ``F w(t)``."""

    G: tuple[Expression, ...] = ()
    F: tuple[tuple[float, ...], ...] = ()
    w: tuple[Expression, ...] = ()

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
        f = tuple(tuple(float(v) for v in row) for row in (F or ()))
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
        """``G(x) + F w(t)`` into ``out`` (input units)."""
        out[:] = 0.0
        if self.G:
            args = (x[0], x[1], x[2], x[3], x[4], t)
            for j, g in enumerate(self.G):
                out[j] = g(*args)
        if self.w:
            wv = [w(t) for w in self.w]
            for j, row in enumerate(self.F):
                out[j] += sum(a * b for a, b in zip(row, wv, strict=True))
        return out

    def evaluate_G(self, t: float, x: np.ndarray, out: np.ndarray) -> np.ndarray:
        """``G(x)`` alone into ``out`` (F w(t) depends on t only: callers tabulate it)."""
        if self.G:
            args = (x[0], x[1], x[2], x[3], x[4], t)
            for j, g in enumerate(self.G):
                out[j] = g(*args)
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
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise AftcError(f"disturbances.wind.{name} must be finite and >= 0, got {v}")
        if not 0 <= self.turbulence_severity <= 7:
            raise AftcError("disturbances.wind.turbulence_severity must be 0..7 (MIL-F-8785C)")
        if self.gust_duration_s <= 0:
            raise AftcError("disturbances.wind.gust_duration_s must be > 0")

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
