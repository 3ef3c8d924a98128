"""A run's wall-clock limit (the scenario's ``timeout_s``, ``run --timeout-s``).

The frame loop asks :meth:`WallClock.passed` at every frame boundary and stops there. A Python
law whose ``compute`` hangs never reaches a boundary, so while such a law runs
(:meth:`WallClock.enter` ... :meth:`WallClock.leave`) a SIGALRM, armed by
:meth:`WallClock.running` in the main thread, raises :class:`WallClockExpired` inside it; the
loop turns that into the same termination. Outside the law the alarm only marks the clock.

An alarm armed already (the campaign's per-run limit, ``backends.run_limited``) is kept: when
it is due first, this one is not armed (the frame-boundary check still applies); otherwise its
handler and its remaining time are restored after the run.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
import time
from collections.abc import Iterator
from types import FrameType

from aftc_jsb.validate import check_limit

REPEAT_S = 0.5  # the alarm repeats while the run goes on: a law that swallows one still ends
WALL_CLOCK_WORDS = "wall-clock limit"  # how the termination starts


class WallClockExpired(BaseException):
    """The wall-clock limit passed inside a Python law (raised by the SIGALRM handler). Not an
    :class:`Exception`, so that a law's own ``except Exception`` does not swallow it."""


class WallClock:
    """The wall-clock limit of one run (``limit_s`` None: no limit).

    Parameters
    ----------
    limit_s : float or None
        The limit, s, counted from :meth:`running` (the first frame).
    """

    def __init__(self, limit_s: float | None) -> None:
        self.limit_s = check_limit(limit_s)
        self._deadline = math.inf
        self._fired = False
        self._inside = False

    def termination(self, t: float) -> str:
        """The termination of a plant stopped by the limit at simulated time ``t``."""
        return f"{WALL_CLOCK_WORDS} {self.limit_s:g} s reached at t = {t:.3f} s"

    def passed(self) -> bool:
        """True once the limit has passed (False without a limit)."""
        return self._fired or time.monotonic() >= self._deadline

    def enter(self) -> None:
        """A Python law starts running: from now the alarm raises inside it.

        Raises
        ------
        WallClockExpired
            The alarm came already.
        """
        self._inside = True
        if self._fired:
            self._inside = False
            raise WallClockExpired()

    def leave(self) -> None:
        """The Python law returned (or raised)."""
        self._inside = False

    def _on_alarm(self, signum: int, frame: FrameType | None) -> None:
        self._fired = True
        if self._inside:
            self._inside = False
            raise WallClockExpired()

    @contextlib.contextmanager
    def running(self, alarm: bool = True) -> Iterator[WallClock]:
        """The clock started; with ``alarm`` (a Python law in the loop) and a limit, SIGALRM
        armed in the main thread for the block, the previous alarm restored after it.

        Parameters
        ----------
        alarm : bool
            Arm SIGALRM (only useful when Python code runs inside the frames).

        Yields
        ------
        WallClock
            This clock.
        """
        self._fired, self._inside = False, False
        if self.limit_s is None:
            self._deadline = math.inf
            yield self
            return
        start = time.monotonic()
        self._deadline = start + self.limit_s
        outer = signal.getitimer(signal.ITIMER_REAL) if _alarms_usable() else None
        if not alarm or outer is None or 0.0 < outer[0] <= self.limit_s:
            yield self  # no alarm here, or an outer one is due first: the boundary check only
            return
        previous = signal.signal(signal.SIGALRM, self._on_alarm)
        try:
            signal.setitimer(signal.ITIMER_REAL, self.limit_s, REPEAT_S)
            yield self
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            signal.signal(signal.SIGALRM, signal.SIG_DFL if previous is None else previous)
            if outer[0] > 0.0:  # the outer alarm, with what was left of it
                left = max(outer[0] - (time.monotonic() - start), 1e-6)
                signal.setitimer(signal.ITIMER_REAL, left, outer[1])


def _alarms_usable() -> bool:
    """SIGALRM can be used: a POSIX timer, and this is the main thread."""
    return hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
