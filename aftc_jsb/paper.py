"""The paper's names and units for x and u (docs/errata.md, item 9), shared by every stage.

``x = [dv, dalpha, dq, dtheta, dh]`` in m/s, deg, deg/s, deg, m and
``u = [de, dc, dp]`` in deg, deg, % throttle. Conversions to and from JSBSim live in
:mod:`aftc_jsb.plant.coords`; this module only names things.
"""

from __future__ import annotations

STATE_NAMES: tuple[str, ...] = ("dv", "dalpha", "dq", "dtheta", "dh")
STATE_UNITS: tuple[str, ...] = ("m/s", "deg", "deg/s", "deg", "m")
STATE_LABELS: tuple[str, ...] = (
    "true airspeed deviation",
    "angle-of-attack deviation",
    "pitch rate",
    "pitch attitude deviation",
    "height error from the glide path",
)
INPUT_NAMES: tuple[str, ...] = ("de", "dc", "dp")
INPUT_UNITS: tuple[str, ...] = ("deg", "deg", "%")
UNITS: dict[str, str] = dict(zip(STATE_NAMES + INPUT_NAMES, STATE_UNITS + INPUT_UNITS, strict=True))
