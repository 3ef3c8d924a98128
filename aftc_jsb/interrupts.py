"""SIGINT and SIGTERM as one exception, :class:`Interrupted` (a KeyboardInterrupt), so that the
code that already stops cleanly on Ctrl-C (the closed loop stops at a frame boundary, a
campaign keeps its finished rows) does the same on SIGTERM.

The CLI installs the handlers for the whole command (:func:`install`, which returns the
function that restores the previous ones); library callers use the context manager::

    with signals_as_interrupts():
        run_and_save(scenario, "out/x")   # SIGTERM: outputs written, Interrupted raised

The exit status of an interrupted command is ``128 + signal number`` (:func:`exit_code`):
130 for SIGINT, 143 for SIGTERM. Handlers can only be set in the main thread; elsewhere the
functions here do nothing.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator
from types import FrameType

HANDLED = (signal.SIGINT, signal.SIGTERM)

_received: list[int] = []  # every signal turned into Interrupted, in order


class Interrupted(KeyboardInterrupt):
    """Raised by the handlers of :func:`signals_as_interrupts` (``signum``: the signal)."""

    def __init__(self, signum: int = signal.SIGINT, note: str = "") -> None:
        super().__init__(note or signal_name(signum))
        self.signum = int(signum)
        self.note = note

    @property
    def signal_name(self) -> str:
        """``SIGINT``, ``SIGTERM``, ..."""
        return signal_name(self.signum)

    @property
    def exit_code(self) -> int:
        """The shell's convention for a command ended by this signal: 128 + its number."""
        return 128 + self.signum


def signal_name(signum: int) -> str:
    """The signal's name (``SIGTERM``), or its number if it has none."""
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


def exit_code(exc: BaseException) -> int:
    """The exit status for an interrupt: 128 + signal number (130 for a plain Ctrl-C)."""
    return exc.exit_code if isinstance(exc, Interrupted) else 128 + signal.SIGINT


def _raise(signum: int, frame: FrameType | None) -> None:
    _received.append(signum)
    raise Interrupted(signum)


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def install(signals: tuple[int, ...] = HANDLED) -> Callable[[], None]:
    """Turn ``signals`` into :class:`Interrupted`; returns the function restoring the old
    handlers."""
    if not _in_main_thread():
        return lambda: None
    previous = {s: signal.signal(s, _raise) for s in signals}

    def restore() -> None:
        for s, handler in previous.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)

    return restore


@contextlib.contextmanager
def signals_as_interrupts(signals: tuple[int, ...] = HANDLED) -> Iterator[None]:
    """Within the block, ``signals`` raise :class:`Interrupted`; the old handlers after it."""
    restore = install(signals)
    try:
        yield
    finally:
        restore()


def received_count() -> int:
    """How many signals have been turned into :class:`Interrupted` so far (a mark)."""
    return len(_received)


def received_since(mark: int) -> int | None:
    """The first signal received after ``mark`` (from :func:`received_count`), if any."""
    return _received[mark] if len(_received) > mark else None


@contextlib.contextmanager
def deferred_signals(signals: tuple[int, ...] = HANDLED) -> Iterator[None]:
    """Hold ``signals`` back during the block (a few renames that must not be split); the
    first one that arrived is delivered, to the previous handler, right after it."""
    if not _in_main_thread():
        yield
        return
    held: list[int] = []
    previous = {s: signal.signal(s, lambda signum, frame: held.append(signum)) for s in signals}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)
        if held:
            signal.raise_signal(held[0])
