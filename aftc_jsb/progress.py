"""Progress bars for long commands: tqdm on a terminal, silent when piped or asked to be quiet."""

from __future__ import annotations

import sys
from typing import Any

from tqdm.auto import tqdm

_quiet = False


def set_quiet(quiet: bool) -> None:
    """Silence every progress bar of this process (the CLI's ``--quiet``)."""
    global _quiet
    _quiet = bool(quiet)


def progress(total: float | None, desc: str, unit: str = "it", **kwargs: Any) -> tqdm:
    """A progress bar on stderr, disabled when stderr is not a terminal or when quiet.

    Use as a context manager and call ``.update(n)``; a disabled bar costs nothing.
    """
    disable = _quiet or not sys.stderr.isatty()
    return tqdm(
        total=total, desc=desc, unit=unit, disable=disable, file=sys.stderr, leave=False, **kwargs
    )
