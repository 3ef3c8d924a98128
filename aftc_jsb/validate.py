"""Shared input checks and TOML reading: each failure is one AftcError naming its cause."""

from __future__ import annotations

import dataclasses
import math
import numbers
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Self, TypeVar

import numpy as np

from aftc_jsb.errors import AftcError

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

Settings = TypeVar("Settings", bound="DataclassInstance")


def read_toml(path: str | Path, what: str = "file") -> dict[str, Any]:
    """A TOML file as a dict; a missing, unreadable or malformed file is one AftcError."""
    p = Path(path)
    if not p.is_file():
        raise AftcError(f"{what} {p} not found")
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise AftcError(f"{p}: not valid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise AftcError(f"{p}: cannot read: {exc}") from None


def check_keys(where: str, given: Iterable[str], allowed: Iterable[str]) -> None:
    """Refuse keys outside ``allowed``, naming them and the allowed ones."""
    allowed = list(allowed)
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise AftcError(
            f"{where}: unknown key(s) {', '.join(unknown)} (allowed: {', '.join(allowed)})"
        )


def settings_from_dict(cls: type[Settings], raw: Any, what: str) -> Settings:
    """A settings dataclass from a plain dict (its ``to_dict()``, a TOML or JSON table).

    Parameters
    ----------
    cls : type
        The dataclass.
    raw : Mapping
        Field name to value; missing fields take their defaults.
    what : str
        How the refusal names the table.

    Returns
    -------
    cls
        ``cls(**raw)``, else one AftcError for a value that is not a table or an unknown key.
    """
    if not isinstance(raw, Mapping):
        raise AftcError(f"{what} must be a table, got {type(raw).__name__}")
    check_keys(what, raw, [f.name for f in dataclasses.fields(cls)])
    return cls(**raw)


class SettingsRecord:
    """A frozen settings dataclass as plain JSON and back: inherit it and name the table in
    ``WHAT`` (how a refusal names it).

    Examples
    --------
    >>> @dataclasses.dataclass(frozen=True)
    ... class Window(SettingsRecord):
    ...     WHAT: ClassVar[str] = "window"
    ...     width_s: float = 1.0
    >>> Window.from_dict(Window(2.0).to_dict())
    Window(width_s=2.0)
    """

    WHAT: ClassVar[str] = "settings"

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dict of every field."""
        return dataclasses.asdict(self)  # type: ignore[call-overload]  # a dataclass subclass

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any]) -> Self:
        """Inverse of :meth:`to_dict`; missing fields take their defaults, unknown ones are
        refused."""
        return settings_from_dict(cls, raw, cls.WHAT)  # type: ignore[type-var]  # as above


def require_keys(where: str, given: Mapping[str, Any], required: Iterable[str]) -> None:
    """Refuse a table missing any of ``required``."""
    missing = [k for k in required if k not in given]
    if missing:
        raise AftcError(f"{where}: missing key(s) {', '.join(missing)}")


def finite(name: str, value: Any) -> float:
    """A finite real number (bools refused)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise AftcError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise AftcError(f"{name} must be finite, got {v}")
    return v


def positive(name: str, value: Any) -> float:
    """A finite number > 0."""
    v = finite(name, value)
    if v <= 0.0:
        raise AftcError(f"{name} must be > 0, got {v}")
    return v


def nonnegative(name: str, value: Any) -> float:
    """A finite number >= 0."""
    v = finite(name, value)
    if v < 0.0:
        raise AftcError(f"{name} must be >= 0, got {v}")
    return v


def check_limit(value: float | None, what: str = "timeout_s") -> float | None:
    """``value`` as a wall-clock limit in seconds: None (no limit) or positive and finite.

    Parameters
    ----------
    value : float or None
        The limit, s.
    what : str
        Its name in the error message.

    Returns
    -------
    float or None
        The checked limit.

    Raises
    ------
    AftcError
        Not a positive finite number.
    """
    if value is None:
        return None
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok or not (math.isfinite(value) and value > 0.0):
        raise AftcError(f"{what}: a wall-clock limit must be a positive finite number of s, "
                        f"got {value!r}")  # fmt: skip
    return float(value)


def integer(
    name: str,
    value: Any,
    minimum: int | None = None,
    maximum: int | None = None,
    why: str = "",
) -> int:
    """An integer (bools and floats refused), optionally >= ``minimum`` and <= ``maximum``;
    ``why`` (the reason for the range) is added to the message."""
    reason = f" ({why})" if why else ""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        if maximum is not None and minimum is not None:
            raise AftcError(
                f"{name} must be an integer in [{minimum}, {maximum}]{reason}, got {value!r}"
            )
        raise AftcError(f"{name} must be an integer, got {value!r}")
    v = int(value)
    if maximum is not None and minimum is not None and not minimum <= v <= maximum:
        raise AftcError(f"{name} must be in [{minimum}, {maximum}]{reason}, got {v}")
    if minimum is not None and v < minimum:
        raise AftcError(f"{name} must be >= {minimum}{reason}, got {v}")
    if maximum is not None and v > maximum:
        raise AftcError(f"{name} must be <= {maximum}{reason}, got {v}")
    return v


def matrix(name: str, value: Any, shape: tuple[int | None, int | None] | None = None) -> np.ndarray:
    """A finite, non-empty 2-D float array, optionally of ``shape`` (None: any size)."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise AftcError(f"{name} must be a real matrix: {e}") from None
    if a.ndim != 2 or a.size == 0:
        raise AftcError(f"{name} must be a non-empty 2-D matrix, got shape {a.shape}")
    if shape is not None:
        rows, cols = shape
        if (rows is not None and a.shape[0] != rows) or (cols is not None and a.shape[1] != cols):
            want = f"{'?' if rows is None else rows}x{'?' if cols is None else cols}"
            raise AftcError(f"{name} must be {want}, got {a.shape[0]}x{a.shape[1]}")
    if not np.all(np.isfinite(a)):
        raise AftcError(f"{name} must be finite (it has NaN or infinite entries)")
    return a


def vector(name: str, value: Any, length: int | None = None) -> np.ndarray:
    """A finite 1-D float array, optionally of ``length``."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise AftcError(f"{name} must be a list of numbers: {e}") from None
    if a.ndim != 1 or (length is not None and a.shape[0] != length):
        want = f"length {length}" if length is not None else "one dimension"
        raise AftcError(f"{name} must be a vector of {want}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise AftcError(f"{name} must be finite (it has NaN or infinite entries)")
    return a
