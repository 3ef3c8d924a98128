"""Typed access to the tables of a scenario file: every getter checks its key's type and range
and names the key in its one-line error; :meth:`Section.done` refuses unknown keys."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from aftc_jsb.errors import AftcError
from aftc_jsb.validate import check_keys, finite, integer

MISSING = object()


class Section:
    """Typed access to one TOML table; unknown keys are reported by :meth:`done`."""

    def __init__(self, raw: Any, where: str) -> None:
        if not isinstance(raw, dict):
            raise AftcError(f"{where}: expected a table, got {type(raw).__name__}")
        self.raw, self.where = raw, where
        self.used: set[str] = set()

    def _get(self, key: str, default: Any) -> Any:
        self.used.add(key)
        if key in self.raw:
            return self.raw[key]
        if default is MISSING:
            raise AftcError(f"{self.where}.{key}: missing")
        return default

    def number(
        self,
        key: str,
        default: Any = MISSING,
        lo: float = -math.inf,
        hi: float = math.inf,
        strict_lo: bool = False,
    ) -> float:
        value = finite(f"{self.where}.{key}", self._get(key, default))
        if value < lo or (strict_lo and value == lo) or value > hi:
            raise AftcError(
                f"{self.where}.{key}: must be {bounds_words(lo, hi, strict_lo)}, got {value:g}"
            )
        return value

    def has(self, key: str) -> bool:
        """Whether ``key`` is given; it is a key this table reads either way (the allowed
        keys of :meth:`done` are exactly the keys the parser asks for, present or not)."""
        self.used.add(key)
        return key in self.raw

    def optional_number(self, key: str, **kw: Any) -> float | None:
        return self.number(key, **kw) if self.has(key) else None

    def integer(
        self,
        key: str,
        default: Any = MISSING,
        lo: int | None = None,
        hi: int | None = None,
        why: str = "",
    ) -> int:
        return integer(f"{self.where}.{key}", self._get(key, default), lo, hi, why)

    def numbers(self, key: str) -> tuple[float, ...]:
        """A list of any length of finite numbers (empty when the key is left out)."""
        value = self._get(key, [])
        if not isinstance(value, list):
            raise AftcError(f"{self.where}.{key}: expected a list of numbers, got {value!r}")
        return tuple(finite(f"{self.where}.{key}[{i}]", v) for i, v in enumerate(value))

    def string(self, key: str, default: Any = MISSING, choices: tuple[str, ...] = ()) -> str:
        value = self._get(key, default)
        if not isinstance(value, str):
            raise AftcError(f"{self.where}.{key}: expected a string, got {value!r}")
        if choices and value not in choices:
            raise AftcError(f"{self.where}.{key}: must be one of {choices}, got {value!r}")
        return value

    def boolean(self, key: str, default: Any = MISSING) -> bool:
        value = self._get(key, default)
        if not isinstance(value, bool):
            raise AftcError(f"{self.where}.{key}: expected true or false, got {value!r}")
        return value

    def vector(self, key: str, size: int, default: Any = MISSING) -> tuple[float, ...]:
        value = self._get(key, default)
        if not isinstance(value, list) or len(value) != size:
            raise AftcError(f"{self.where}.{key}: expected a list of {size} numbers, got {value!r}")
        return tuple(finite(f"{self.where}.{key}", v) for v in value)

    def pair(self, key: str, default: Any = MISSING) -> tuple[float, float]:
        a, b = self.vector(key, 2, default)
        return a, b

    def triple(self, key: str, default: Any = MISSING) -> tuple[float, float, float]:
        a, b, c = self.vector(key, 3, default)
        return a, b, c

    def square(self, key: str, size: int, default: Any = MISSING) -> tuple[tuple[float, ...], ...]:
        """A matrix given as a scalar (times I), a diagonal list, or a list of rows."""
        return square_matrix(self._get(key, default), size, f"{self.where}.{key}")

    def table(self, key: str) -> Section:
        return Section(self._get(key, {}), f"{self.where}.{key}")

    def tables(self, key: str) -> list[Section]:
        value = self._get(key, [])
        if not isinstance(value, list):
            raise AftcError(f"{self.where}.{key}: expected an array of tables")
        return [Section(v, f"{self.where}.{key}[{i}]") for i, v in enumerate(value)]

    def strings(self, key: str) -> list[str] | None:
        value = self._get(key, None)
        if value is None:
            return None
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise AftcError(f"{self.where}.{key}: expected a list of expression strings")
        return value

    def done(self) -> None:
        check_keys(self.where, self.raw, sorted(self.used))


def bounds_words(lo: float, hi: float, strict_lo: bool) -> str:
    """The allowed range in words: "> 0", "in (0, 3600]", "in [0, 1]", ">= 0", "<= 5"."""
    if math.isinf(hi):
        return f"> {lo:g}" if strict_lo else f">= {lo:g}"
    if math.isinf(lo):
        return f"<= {hi:g}"
    return f"in ({lo:g}, {hi:g}]" if strict_lo else f"in [{lo:g}, {hi:g}]"


def square_matrix(value: Any, size: int, where: str) -> tuple[tuple[float, ...], ...]:
    if isinstance(value, int | float) and not isinstance(value, bool):
        rows = (np.eye(size) * finite(where, value)).tolist()
    elif (
        isinstance(value, list)
        and len(value) == size
        and all(not isinstance(v, list) for v in value)
    ):
        rows = np.diag([finite(where, v) for v in value]).tolist()
    elif (
        isinstance(value, list)
        and len(value) == size
        and all(isinstance(r, list) and len(r) == size for r in value)
    ):
        rows = [[finite(where, v) for v in r] for r in value]
    else:
        raise AftcError(
            f"{where}: expected a number, {size} diagonal entries or {size}x{size} rows"
        )
    return tuple(tuple(r) for r in rows)


def check_weights(Q: Any, R: Any, where: str) -> None:
    Qa, Ra = np.array(Q), np.array(R)
    if not np.allclose(Qa, Qa.T) or np.linalg.eigvalsh(Qa).min() < -1e-12:
        raise AftcError(f"{where}.Q: must be symmetric positive semi-definite")
    if not np.allclose(Ra, Ra.T) or np.linalg.eigvalsh(Ra).min() <= 0:
        raise AftcError(f"{where}.R: must be symmetric positive definite")
