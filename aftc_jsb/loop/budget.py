"""A run's memory and log size, decided from duration x rate x columns before any work.

Every per-frame array of a run is preallocated (:mod:`aftc_jsb.loop.layout`), so its size
follows from the frame count, the number of inputs ``m`` and of integrators ``q``, and
whether a ship or the trajectory is logged:

- the loop's arrays (:class:`aftc_jsb.loop.closed_loop.ClosedLoop`): the time vector, the
  log ``LL`` (2, frames, LOG_ROWS, N_WORK), the eq.-17 table of the log (3, frames, m), the
  fault tables ``FT`` (FT_ROWS, frames, m) with the linear plant's copy and their stack,
  the law's tables (TAB_ROWS + 1 per frame), the ship's table (frames, TB_SIZE) and the
  trajectory (frames, 6), plus the set-up's temporaries (gamma(t_k) as a Python list);
- the log's DataFrame (:meth:`aftc_jsb.loop.outputs.RunLog.frame`: its float and boolean
  columns) and its Arrow copy while ``log.parquet`` is written (the file is at most the
  DataFrame's size: every column is 8 bytes a frame before compression).

The peak is taken as the sum (the loop's arrays, the DataFrame and its Arrow copy). A run
whose peak passes the limit (:func:`memory_limit_bytes`: half the physical memory, at most
``DEFAULT_CAP_GIB``; the environment variable ``AFTC_JSB_MAX_RUN_MEMORY_GB`` overrides it)
is refused by :func:`check_run_budget` before any trim or JSBSim work, naming both figures.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING

from aftc_jsb.carrier.ship import CS_SIZE
from aftc_jsb.errors import AftcError
from aftc_jsb.loop.layout import FT_EQ17_ROWS, FT_ROWS, LOG_ROWS, N_WORK, TAB_ROWS
from aftc_jsb.loop.ship import TB_SIZE, TRAJECTORY_PROPERTIES
from aftc_jsb.plant.coords import N_STATES

if TYPE_CHECKING:
    from aftc_jsb.scenario.parse import Scenario

MEMORY_ENV = "AFTC_JSB_MAX_RUN_MEMORY_GB"
RAM_FRACTION = 0.5  # the default limit: this share of the physical memory ...
DEFAULT_CAP_GIB = 64.0  # ... and at most this much
FALLBACK_GIB = 8.0  # when the physical memory cannot be read
GIB = 2**30
FLOAT = 8  # bytes of a float64 (and of an int64)
N_ESTIMATES = 4  # k4_hat, k5_hat, norm_RKx, est_frozen (outputs._ESTIMATES)
N_SIGNALS = 3  # ucmd_, u_, dist_ per input and plant
SETUP_FLOATS = 4  # gamma(t_k) as a list of Python floats (8 + 24 bytes a frame)


@dataclass(frozen=True)
class RunSize:
    """A run's estimated size in bytes: the loop's arrays, the log's DataFrame, the peak."""

    frames: int
    loop_bytes: int
    frame_bytes: int

    @property
    def log_bytes(self) -> int:
        """``log.parquet`` before compression (an upper bound on the file)."""
        return self.frame_bytes

    @property
    def peak_bytes(self) -> int:
        """The loop's arrays, the DataFrame and its Arrow copy while the log is written."""
        return self.loop_bytes + 2 * self.frame_bytes


def log_columns(m: int, q: int = 0, ship: bool = False, track: bool = False) -> tuple[int, int]:
    """(float columns, boolean columns) of the log's DataFrame, as ``RunLog.frame`` builds them
    for both plant slots: t; per plant x, z, ucmd/u/dist and the estimates, the 6-DOF's
    positions, the eq.-17 faults; with a ship its CS columns, with ``track`` the trajectory."""
    per_plant = N_STATES + q + N_SIGNALS * m + N_ESTIMATES
    floats = 1 + 2 * per_plant + m + FT_EQ17_ROWS * m
    floats += (CS_SIZE if ship else 0) + (len(TRAJECTORY_PROPERTIES) if track else 0)
    return floats, 2 * m  # sat_<input> of each plant: one byte a frame


def loop_floats_per_frame(m: int, ship: bool = False, track: bool = False) -> int:
    """float64 values a frame of the loop's preallocated arrays hold (see the module doc)."""
    log = 1 + 2 * LOG_ROWS * N_WORK + FT_EQ17_ROWS * m  # t, LL, the log's fault table
    faults = 4 * FT_ROWS * m  # FT, the linear plant's copy, and both stacked for the kernel
    law = TAB_ROWS + 1 + SETUP_FLOATS  # gamma and c_bar, the segment, gamma's Python list
    extra = (TB_SIZE if ship else 0) + (len(TRAJECTORY_PROPERTIES) if track else 0)
    return log + faults + law + extra


def run_size(frames: int, m: int, q: int = 0, ship: bool = False, track: bool = False) -> RunSize:
    """The size of a run, from its layout alone.

    Parameters
    ----------
    frames : int
        Frames of the run (duration x rate).
    m, q : int
        Inputs, and integrator states of the law's integral action.
    ship, track : bool
        Whether the ship's table and the trajectory are logged.

    Returns
    -------
    RunSize
        The loop's arrays and the log's DataFrame, in bytes.
    """
    floats, flags = log_columns(m, q, ship, track)
    loop = frames * (FLOAT * loop_floats_per_frame(m, ship, track) + 1)  # + FT's changed flag
    return RunSize(frames, loop, frames * (FLOAT * floats + flags))


def physical_memory_bytes() -> int | None:
    """The machine's physical memory (``os.sysconf``), or None where it cannot be read."""
    try:
        pages, page = os.sysconf("SC_PHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, OSError, ValueError):
        return None
    return pages * page if pages > 0 and page > 0 else None


def memory_limit_bytes() -> tuple[int, str]:
    """The largest peak a run may have.

    Returns
    -------
    tuple of (int, str)
        The limit in bytes: ``AFTC_JSB_MAX_RUN_MEMORY_GB`` (GiB, a number > 0) if set, else
        ``RAM_FRACTION`` of the physical memory, at most ``DEFAULT_CAP_GIB``
        (``FALLBACK_GIB`` if it cannot be read); and where it comes from, for messages.

    Raises
    ------
    AftcError
        The environment variable is not a positive finite number.
    """
    text = os.environ.get(MEMORY_ENV, "").strip()
    if text:
        try:
            gib = float(text)
        except ValueError:
            gib = math.nan
        if not (math.isfinite(gib) and gib > 0):
            raise AftcError(f"{MEMORY_ENV} must be a number of GiB > 0, got {text!r}")
        return int(gib * GIB), f"{MEMORY_ENV} = {text}"
    ram = physical_memory_bytes()
    if ram is None:
        return int(FALLBACK_GIB * GIB), f"memory size unknown; {MEMORY_ENV} sets the limit"
    limit = min(int(RAM_FRACTION * ram), int(DEFAULT_CAP_GIB * GIB))
    share = f"{RAM_FRACTION:.0%} of {ram / GIB:.1f} GiB, at most {DEFAULT_CAP_GIB:g} GiB"
    return limit, f"{share}; {MEMORY_ENV} sets it"


def check_run_budget(
    scenario: Scenario, dt: float, six: bool = True, track: bool = False
) -> RunSize:
    """Refuse a run whose estimated peak memory passes :func:`memory_limit_bytes`.

    Parameters
    ----------
    scenario : Scenario
        The run's scenario (duration, inputs, integral action, ship).
    dt : float
        The frame period, s.
    six : bool
        Whether the 6-DOF flies (a ship's table is logged only then).
    track : bool
        Whether the trajectory is logged (``run --acmi``).

    Returns
    -------
    RunSize
        The estimate.

    Raises
    ------
    AftcError
        One line naming the frames, the estimate, the size of ``log.parquet`` and the limit.
    """
    frames = int(round(scenario.duration_s / dt))
    m, q = len(scenario.input_names), len(scenario.law.integral)
    size = run_size(frames, m, q, ship=six and scenario.ship is not None, track=six and track)
    limit, why = memory_limit_bytes()
    if size.peak_bytes > limit:
        raise AftcError(
            f"scenario {scenario.name}: {scenario.duration_s:g} s at {1.0 / dt:g} Hz is "
            f"{frames:,} frames, which needs about {size.peak_bytes / GIB:.1f} GiB of memory "
            f"(log.parquet up to {size.log_bytes / GIB:.1f} GiB), more than the limit of "
            f"{limit / GIB:.1f} GiB ({why}); shorten duration_s or lower the rate"
        )
    return size
