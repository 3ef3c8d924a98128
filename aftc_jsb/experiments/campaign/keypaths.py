"""Key paths into a scenario's TOML: ``"faults[0].rho"`` <-> ``("faults", 0, "rho")``, and
reading, writing and kind-checking the value a path addresses."""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

Steps = tuple[str | int, ...]

# keys whose value may be a number or an expression string
EXPRESSION_PATHS: frozenset[Steps] = frozenset({("law", "gamma")})
_SEGMENT = re.compile(r"([A-Za-z_][A-Za-z0-9_\-]*)((?:\[\d+\])*)")


def parse_key_path(text: str) -> Steps:
    """``"faults[0].rho"`` -> ``("faults", 0, "rho")``; ValueError if malformed."""
    if not isinstance(text, str) or not text:
        raise ValueError("empty key path")
    steps: list[str | int] = []
    for segment in text.split("."):
        m = _SEGMENT.fullmatch(segment)
        if m is None:
            raise ValueError(f"malformed key path {text!r} (expected e.g. 'faults[0].rho')")
        steps.append(m.group(1))
        steps.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return tuple(steps)


def format_key_path(steps: Sequence[str | int]) -> str:
    """The inverse of :func:`parse_key_path`."""
    out = ""
    for s in steps:
        out += f"[{s}]" if isinstance(s, int) else (f".{s}" if out else s)
    return out


def lookup(raw: Any, steps: Steps) -> Any:
    """The value at ``steps``; KeyError with the reason if it is not there."""
    node = raw
    for i, step in enumerate(steps):
        here = format_key_path(steps[:i]) or "the scenario"
        if isinstance(step, int):
            if not isinstance(node, list):
                raise KeyError(f"{here} is not a list")
            if step >= len(node):
                raise KeyError(f"{here} has {len(node)} item(s), no [{step}]")
        elif not isinstance(node, dict):
            raise KeyError(f"{here} is not a table")
        elif step not in node:
            raise KeyError(f"{here} has no key '{step}'")
        node = node[step]
    return node


def assign(raw: dict[str, Any], steps: Steps, value: Any, create: bool = False) -> None:
    """Set the value at ``steps``; it must exist unless ``create`` (missing tables and a
    missing last key are then created; list items never are)."""
    node: Any = raw
    for i, step in enumerate(steps[:-1]):
        if create and isinstance(node, dict) and isinstance(step, str) and step not in node:
            node[step] = {} if isinstance(steps[i + 1], str) else []
        node = lookup(raw, steps[: i + 1])
    last = steps[-1]
    if isinstance(last, int) or not create:
        lookup(raw, steps)
    elif not isinstance(node, dict):
        raise KeyError(f"{format_key_path(steps[:-1]) or 'the scenario'} is not a table")
    node[last] = value


def value_kind(value: Any) -> str:
    """The TOML kind of a value: number, string, boolean, list or table."""
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int | float):
        return "number"
    if isinstance(value, str):
        return "string"
    if isinstance(value, list):
        return "list"
    if isinstance(value, dict):
        return "table"
    return type(value).__name__


def compatible(steps: Steps, old: Any, new: Any) -> bool:
    """Whether ``new`` may replace ``old`` at ``steps`` (same kind, or number/expression)."""
    a, b = value_kind(old), value_kind(new)
    if a == b:
        return True
    return tuple(steps) in EXPRESSION_PATHS and {a, b} <= {"number", "string"}
