"""Reading scenario and campaign TOML within sizes decided before the work.

A file that is too large, nests too deep, holds an integer outside TOML's 64-bit range, a
key or a string too long, or a ``name`` longer than a name can be is refused with one
:class:`~aftc_jsb.errors.AftcError` line naming the file and the key (or the line), in well
under a second, before any value is used:

- the file: at most ``MAX_TOML_BYTES``, checked before it is read;
- dotted keys (``a.b.c = 1``, ``[a.b.c]``): at most ``MAX_DEPTH`` parts, found in the text
  before :mod:`tomllib` parses it (tomllib's time grows with the square of their length);
- nesting of tables and arrays: at most ``MAX_DEPTH`` levels (tomllib's ``RecursionError``
  on thousands of levels is caught and the line named);
- integers: within [-2**63, 2**63 - 1], as TOML 1.0 specifies;
- keys: at most ``MAX_KEY_CHARS`` characters; strings at most ``MAX_STRING_CHARS``, and the
  value of a key called ``name`` at most ``MAX_NAME_CHARS``.
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from pathlib import Path
from typing import Any

from aftc_jsb.errors import AftcError

MAX_TOML_BYTES = 1_048_576  # 1 MiB: the largest shipped file has 3.5 kB
MAX_DEPTH = 32  # levels of tables and arrays, and parts of one dotted key (shipped: 6)
MAX_KEY_CHARS = 200
MAX_NAME_CHARS = 200  # scenario and campaign names (they name files and rows)
# any other string: as long as a file may be (a dict built in Python may hold longer); the
# values that have a tighter limit of their own (a G(x) expression, 10,000) check it themselves
MAX_STRING_CHARS = MAX_TOML_BYTES
INT_MIN, INT_MAX = -(2**63), 2**63 - 1
_EXCERPT = 40  # characters of a refused key or value shown in a message

# strings (triple-quoted first) and comments, so that what is left is keys and bare values
_STRINGS_AND_COMMENTS = re.compile(
    r'"""[\s\S]*?"""|\'\'\'[\s\S]*?\'\'\'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|#[^\n]*'
)
_DOTTED = re.compile(rf"(?<![\w-])[\w-]++(?:[ \t]*+\.[ \t]*+[\w-]++){{{MAX_DEPTH},}}")
_BRACKETS = re.compile(r"[\[\]{}]")
_LONG_DIGITS = re.compile(r"\d{4300,}")


def read_toml_bounded(path: str | Path, what: str = "file") -> dict[str, Any]:
    """A TOML file as a dict, within the limits of this module.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file is, for the messages (``scenario file``, ``campaign spec``).

    Returns
    -------
    dict
        The parsed TOML.

    Raises
    ------
    AftcError
        The file is missing, unreadable, not TOML, or past a limit (one line naming the key
        or the line).
    """
    p = Path(path)
    if not p.is_file():
        raise AftcError(f"{what} {p} not found")
    size = p.stat().st_size
    if size > MAX_TOML_BYTES:
        raise AftcError(f"{p}: {size:,} bytes, more than a {what} may have ({MAX_TOML_BYTES:,})")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise AftcError(f"{p}: cannot read: {exc}") from None
    bare = _bare(text)
    _check_dotted_keys(bare, text, p)
    raw = _parse(text, bare, p)
    check_toml_tree(raw, str(p))
    return raw


def _parse(text: str, bare: str, p: Path) -> dict[str, Any]:
    """tomllib's parse, each of its failures one AftcError."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise AftcError(f"{p}: not valid TOML: {exc}") from None
    except RecursionError:
        raise AftcError(
            f"{p}: {_where(text, _deepest(bare))}: tables and arrays nested more than "
            f"{MAX_DEPTH} levels deep"
        ) from None
    except ValueError:  # an integer of more digits than int() converts (4300)
        match = _LONG_DIGITS.search(bare)
        at = _where(text, match.start(), bare) if match else "an integer"
        raise AftcError(
            f"{p}: {at}: an integer of thousands of digits, outside the 64-bit range of TOML "
            "integers"
        ) from None


def _bare(text: str) -> str:
    """``text`` with every string replaced by ``s`` and every comment removed (line breaks
    kept, so that offsets give the same line numbers)."""

    def keep_lines(match: re.Match[str]) -> str:
        body = match.group()
        return ("" if body.startswith("#") else "s") + "\n" * body.count("\n")

    return _STRINGS_AND_COMMENTS.sub(keep_lines, text)


def _check_dotted_keys(bare: str, text: str, p: Path) -> None:
    """Refuse a dotted key of more than MAX_DEPTH parts (``bare``: see :func:`_bare`)."""
    match = _DOTTED.search(bare)
    if match is not None:
        line = bare[: match.start()].count("\n") + 1
        raise AftcError(
            f"{p}: line {line}: a dotted key of more than {MAX_DEPTH} parts "
            f"({_short(match.group())})"
        )


def _deepest(bare: str) -> int:
    """The offset where tables and arrays first nest deeper than MAX_DEPTH (0: nowhere)."""
    depth = 0
    for match in _BRACKETS.finditer(bare):
        depth += 1 if match.group() in "[{" else -1
        if depth > MAX_DEPTH:
            return match.start()
    return 0


def _where(text: str, offset: int, bare: str | None = None) -> str:
    """``line N (key K)`` of ``offset`` (in ``bare``, which keeps ``text``'s line breaks)."""
    lines = (bare if bare is not None else text)[:offset].count("\n")
    line = text.split("\n")[lines]
    key, eq, _ = line.partition("=")
    named = f" (key {_short(key.strip())})" if eq and key.strip() else ""
    return f"line {lines + 1}{named}"


def _short(text: str) -> str:
    """``text`` cut to _EXCERPT characters, with its length when cut."""
    if len(text) <= _EXCERPT:
        return text
    return f"{text[:_EXCERPT]}... ({len(text):,} characters)"


def check_toml_tree(raw: Any, where: str) -> None:
    """Refuse parsed TOML (or a dict built like it) past a limit of this module.

    Parameters
    ----------
    raw : Any
        The parsed file.
    where : str
        The file (or what the dict is), starting each message.

    Raises
    ------
    AftcError
        Nesting past MAX_DEPTH, a key longer than MAX_KEY_CHARS, a string longer than
        MAX_STRING_CHARS (a ``name`` longer than MAX_NAME_CHARS), an integer outside 64 bits.
    """
    stack: list[tuple[tuple[str | int, ...], Any]] = [((), raw)]
    while stack:
        path, value = stack.pop()
        if isinstance(value, dict | list):
            if len(path) >= MAX_DEPTH:
                raise AftcError(
                    f"{where}: {_key_path(path)}: tables and arrays nested more than "
                    f"{MAX_DEPTH} levels deep"
                )
            items = value.items() if isinstance(value, dict) else enumerate(value)
            for key, item in items:
                if isinstance(key, str) and len(key) > MAX_KEY_CHARS:
                    raise AftcError(
                        f"{where}: key {_short(key)} is longer than {MAX_KEY_CHARS} characters"
                    )
                stack.append(((*path, key), item))
        else:
            _check_scalar(path, value, where)


def _check_scalar(path: tuple[str | int, ...], value: Any, where: str) -> None:
    """One string or integer of :func:`check_toml_tree`."""
    if isinstance(value, str):
        limit = MAX_NAME_CHARS if path and path[-1] == "name" else MAX_STRING_CHARS
        if len(value) > limit:
            raise AftcError(
                f"{where}: {_key_path(path)}: {len(value):,} characters, more than the "
                f"{limit:,} it may have"
            )
    elif isinstance(value, int) and not isinstance(value, bool) and not INT_MIN <= value <= INT_MAX:
        digits = int(value.bit_length() * math.log10(2)) + 1  # str() refuses past 4300 digits
        raise AftcError(
            f"{where}: {_key_path(path)}: an integer of {digits} digits, outside the 64-bit "
            "range of TOML integers"
        )


def _key_path(path: tuple[str | int, ...]) -> str:
    """``faults[0].rho``: keys joined by dots (quoted when not bare), indices in brackets."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            text = part if re.fullmatch(r"[\w-]+", part) else json.dumps(part)
            out += f".{text}" if out else text
    return _short(out) if out else "the file"
