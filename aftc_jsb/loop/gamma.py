"""gamma(t) of (27), (29)-(31): a bounded positive function of time, from a number, a dict
or a callable."""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping
from typing import Any

from aftc_jsb.errors import AftcError
from aftc_jsb.validate import nonnegative, positive

GammaFn = Callable[[float], float]
"""gamma(t) of (27), (29)-(31): a bounded positive function of time."""

GammaSpec = float | int | Mapping[str, Any] | GammaFn


class ConstantGamma:
    """gamma(t) = value (the paper's section-4 choice, 0.02)."""

    __slots__ = ("value",)

    def __init__(self, value: float) -> None:
        self.value = positive("gamma value", value)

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
        self.value = positive("gamma value", value)
        self.rate = nonnegative("gamma rate", rate)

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


def gamma_to_dict(gamma: GammaFn) -> dict[str, Any]:
    to_dict = getattr(gamma, "to_dict", None)
    if callable(to_dict):
        return dict(to_dict())
    return {"kind": "callable", "repr": repr(gamma)}
