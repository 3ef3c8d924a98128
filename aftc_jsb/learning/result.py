"""The learned gain K_t (20) and its diagnostics, as a JSON-serialisable dataclass."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aftc_jsb.atomic import write_json_atomic
from aftc_jsb.errors import AftcError
from aftc_jsb.validate import matrix

_ARRAY_FIELDS = ("K", "P", "Q", "R", "offset")


@dataclass(eq=False)
class LearnResult:
    """Learned gain K_t = R^-1 B^T P_t (20) with P_t solving (19)/(21), plus diagnostics."""

    K: np.ndarray
    P: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    method: str
    iterations: int
    converged: bool
    residuals: list[float]
    condition_number: float
    rank: int
    rank_needed: int
    n_intervals: int
    interval_s: float
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    units: dict[str, str]
    provenance: dict[str, Any]
    history: list[float]
    affine: bool = True
    quadrature: str = "corrected"
    window: str = "box"
    offset: np.ndarray | None = None
    closed_loop_max_real: float = math.nan
    elapsed_s: float = 0.0
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dict (arrays as nested lists, non-finite floats as None)."""
        out: dict[str, Any] = {}
        for f in self.__dataclass_fields__:
            v = getattr(self, f)
            if isinstance(v, np.ndarray):
                v = v.tolist()
            elif isinstance(v, tuple):
                v = list(v)
            elif isinstance(v, float) and not math.isfinite(v):
                v = None
            out[f] = v
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> LearnResult:
        """Inverse of to_dict(); AftcError on missing or malformed fields."""
        missing = [f for f in ("K", "P", "Q", "R", "method") if f not in d]
        if missing:
            raise AftcError(f"LearnResult dict lacks {', '.join(missing)}")
        kwargs: dict[str, Any] = {}
        try:
            for f, spec in cls.__dataclass_fields__.items():
                if f in d:
                    kwargs[f] = _field_value(f, spec.type, d[f])
            return cls(**kwargs)
        except (TypeError, ValueError) as exc:
            raise AftcError(f"LearnResult dict is malformed: {exc}") from None

    def save_json(self, path: str | os.PathLike[str]) -> None:
        """Write JSON atomically (temp file in the same directory, then os.replace)."""
        write_json_atomic(path, self.to_dict())


def _field_value(name: str, kind: Any, value: Any) -> Any:
    """One field of a LearnResult dict as the dataclass holds it (TypeError/ValueError if not).

    Parameters
    ----------
    name : str
        The field's name.
    kind : Any
        The field's annotation (a string under ``from __future__ import annotations``).
    value : Any
        The field's value in the dict.

    Returns
    -------
    Any
        Arrays as float arrays (named in the error), name lists as tuples, None floats as NaN.
    """
    if name in _ARRAY_FIELDS and value is not None:
        try:
            return np.array(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name} is not a numeric array ({exc})") from None
    if name in ("state_names", "input_names"):
        return tuple(value)
    if value is None and kind in ("float", float):
        return math.nan
    return value


def load_json(path: str | os.PathLike[str]) -> LearnResult:
    """Read a LearnResult written by LearnResult.save_json."""
    try:
        with open(path, encoding="utf-8") as fh:
            d = json.load(fh)
    except OSError as exc:
        raise AftcError(f"cannot read {os.fspath(path)}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise AftcError(f"{os.fspath(path)} is not JSON: {exc}") from None
    if not isinstance(d, dict):
        raise AftcError(f"{os.fspath(path)} does not hold a LearnResult object")
    return LearnResult.from_dict(d)


@dataclass(eq=False)
class SolverOutput:
    """What a learner (VI, PI) hands to the shared post-processing of ``learn``."""

    method: str
    P: np.ndarray  # P_t of (19)/(21)
    K: np.ndarray  # K_t = R^-1 B^T P_t (20)
    pd: np.ndarray | None  # P d, the affine unknowns (None without the affine term)
    iterations: int
    converged: bool
    history: list[float]  # |P_k+1 - P_k| per iteration
    residuals: list[float]  # relative least-squares residual per iteration
    notes: list[str] = field(default_factory=list)


def load_gain_matrix(path: str | os.PathLike[str], shape: tuple[int, int]) -> np.ndarray:
    """The ``K`` (m x n) of a gain JSON file (a saved LearnResult, or any ``{"K": ...}``)."""
    name = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as fh:
            d = json.load(fh)
    except OSError as exc:
        raise AftcError(f"cannot read gain file {name}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise AftcError(f"gain file {name} is not JSON: {exc}") from None
    if not isinstance(d, dict) or "K" not in d:
        raise AftcError(f"gain file {name} holds no K (a JSON object with key K)")
    return matrix(f"K of {name}", d["K"], shape)
