"""Where a flight may go, and the one check of it: stop codes, limits vector, messages.

The check itself is :func:`envelope_code`, a numba-compatible function that the compiled
frame (:mod:`aftc_jsb.loop.kernel`), the Python-law frame and stream collection
(:mod:`aftc_jsb.sysid.streams`, through :meth:`Envelope.violation`) all call. Stop codes
are named here once; :func:`stop_message` turns a code into words.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from aftc_jsb.errors import AftcError
from aftc_jsb.jit import njit
from aftc_jsb.paper import STATE_NAMES, STATE_UNITS
from aftc_jsb.units import FT_PER_M

# --- stop codes (a plant's reason to stop; 0 = inside the envelope) ---------------------
STOP_NONE = 0
STOP_DV = 1  # |dv| beyond its limit (codes 1..5 are 1 + the state's index)
STOP_DALPHA = 2
STOP_DTHETA = 4
STOP_DH = 5
STOP_STALL = 6  # alpha beyond alpha_max
STOP_GROUND_PROXIMITY = 7  # AGL below min_agl
STOP_GROUND_CONTACT = 8  # weight on wheels
STOP_NONFINITE = 9  # a non-finite state
STOP_DIVERGED = 10  # the law's estimates overflowed (or u became non-finite)
STOP_STATE_DIVERGED = 11  # the linear plant's |x| beyond LINEAR_LIMIT
STOP_DECK = 12  # the hook reached the ship's deck, its ramp or the landing area's end
DECK_STOP_WORDS = "hook at the deck"  # its termination (the landing section says which way)
STOP_FIRST_STATE = STOP_DV

# --- the limits vector that envelope_code reads -----------------------------------------
LIM_DV, LIM_DALPHA, LIM_DQ, LIM_DTHETA, LIM_DH = 0, 1, 2, 3, 4  # |x_i| limits (dq: none)
LIM_ALPHA_MAX = 5
LIM_MIN_AGL = 6
LIM_SIZE = 7


@dataclass(frozen=True)
class Envelope:
    """Where a data-collection or closed-loop run may go; leaving it stops the run."""

    max_abs_dv_mps: float = 20.0
    max_abs_dalpha_deg: float = 6.0
    max_abs_dtheta_deg: float = 15.0
    max_abs_dh_m: float = 150.0
    min_agl_ft: float = 50.0
    alpha_max_deg: float = 15.0

    def limits(self) -> np.ndarray:
        """The limits as the vector :func:`envelope_code` reads (LIM_* layout)."""
        out = np.empty(LIM_SIZE)
        out[LIM_DV] = self.max_abs_dv_mps
        out[LIM_DALPHA] = self.max_abs_dalpha_deg
        out[LIM_DQ] = math.inf
        out[LIM_DTHETA] = self.max_abs_dtheta_deg
        out[LIM_DH] = self.max_abs_dh_m
        out[LIM_ALPHA_MAX] = self.alpha_max_deg
        out[LIM_MIN_AGL] = self.min_agl_ft
        return out

    def violation(self, x: np.ndarray, alpha_deg: float, agl_ft: float) -> str | None:
        """Why (x, alpha, AGL) is outside the envelope, or None."""
        code = envelope_code(np.asarray(x, dtype=float), alpha_deg, agl_ft, self.limits())
        if code == STOP_NONE:
            return None
        return stop_message(code, x, alpha_deg, agl_ft, self)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return asdict(self)


SHIP_MIN_AGL_FT = 10.0  # with a ship the deck decides; the sea is the last stop


def run_envelope(ship: bool = False) -> Envelope:
    """The envelope a run stops at: the default one, with the ground-proximity stop lowered to
    SHIP_MIN_AGL_FT above the sea when a ship's deck (60 ft up) ends the approach (``ship``)."""
    return Envelope(min_agl_ft=SHIP_MIN_AGL_FT) if ship else Envelope()


def check_initial_state(
    x0: tuple[float, ...], altitude_ft: float, envelope: Envelope, where: str
) -> None:
    """Refuse an x(0) outside ``envelope`` at t = 0 (the run would stop before its first frame).

    Parameters
    ----------
    x0 : tuple of float
        The initial deviation (dv, dalpha, dq, dtheta, dh) in paper units.
    altitude_ft : float
        The trim altitude above the sea, ft (dh is added to it for the ground-proximity stop).
    envelope : Envelope
        The envelope the run stops at.
    where : str
        The key's place in the scenario (``scenario.initial.x0``), for the message.

    Raises
    ------
    AftcError
        Naming the component, its limit and the envelope.
    """
    lim = envelope.limits()
    for i, (name, unit) in enumerate(zip(STATE_NAMES, STATE_UNITS, strict=True)):
        if abs(x0[i]) > lim[i]:
            raise AftcError(
                f"{where}[{i}] ({name}) = {x0[i]:g} {unit} is outside the envelope at t = 0 "
                f"(|{name}| <= {lim[i]:g} {unit}, plant.envelope.Envelope): the run would stop "
                "before its first frame"
            )
    agl = altitude_ft + x0[LIM_DH] * FT_PER_M
    if agl < envelope.min_agl_ft:
        raise AftcError(
            f"{where}[{LIM_DH}] (dh) = {x0[LIM_DH]:g} m puts the aircraft {agl:.0f} ft above "
            f"the sea at t = 0, below the envelope's {envelope.min_agl_ft:g} ft: the run would "
            "stop before its first frame"
        )


@njit(cache=True, inline="always")
def envelope_code(x: np.ndarray, alpha_deg: float, agl_ft: float, limits: np.ndarray) -> int:
    """STOP_NONE inside the envelope, else the code of the first limit that failed.

    Order: non-finite state, ground proximity, stall margin, then |x_i| in state order.
    """
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return STOP_NONFINITE
    if not math.isfinite(alpha_deg):
        return STOP_NONFINITE
    if agl_ft < limits[LIM_MIN_AGL]:
        return STOP_GROUND_PROXIMITY
    if alpha_deg > limits[LIM_ALPHA_MAX]:
        return STOP_STALL
    for i in range(LIM_ALPHA_MAX):
        if abs(x[i]) > limits[i]:
            return STOP_FIRST_STATE + i
    return STOP_NONE


def stop_message(
    code: int, x: np.ndarray, alpha_deg: float, agl_ft: float, envelope: Envelope
) -> str:
    """Words for a stop code (without the time, which the caller appends once)."""
    lim = envelope.limits()
    if STOP_FIRST_STATE <= code < STOP_FIRST_STATE + LIM_ALPHA_MAX:
        i = code - STOP_FIRST_STATE
        return f"envelope: |{STATE_NAMES[i]}| = {abs(x[i]):.2f} > {lim[i]:g}"
    if code == STOP_GROUND_PROXIMITY:
        return f"ground proximity: {agl_ft:.0f} ft AGL < {lim[LIM_MIN_AGL]:g} ft"
    if code == STOP_STALL:
        return f"stall margin: alpha {alpha_deg:.1f} deg > {lim[LIM_ALPHA_MAX]:g} deg"
    return _FIXED_MESSAGES.get(code, f"stop code {code}")


_FIXED_MESSAGES = {
    STOP_NONFINITE: "non-finite state",
    STOP_GROUND_CONTACT: "ground contact (weight on wheels)",
    STOP_DIVERGED: "adaptive estimates diverged",
    STOP_STATE_DIVERGED: "linear state diverged",
    STOP_DECK: DECK_STOP_WORDS,
}
