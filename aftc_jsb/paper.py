"""The paper's names and units for x and u (docs/errata.md, item 9), shared by every stage.

``x = [dv, dalpha, dq, dtheta, dh]`` in m/s, deg, deg/s, deg, m and
``u = [de, dc, dp]`` in deg, deg, % throttle. Conversions to and from JSBSim live in
:mod:`aftc_jsb.plant.coords`; this module only names things.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from aftc_jsb.validate import settings_from_dict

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


@dataclass(frozen=True)
class Channels:
    """The names and units of logged streams' columns, as identification and learning take them.

    Each stage checks them against its data (a count that does not match the columns is one
    AftcError there) and fills what is left out.

    Parameters
    ----------
    state_names : sequence of str, optional
        One name per state column (default: :data:`STATE_NAMES` when there are five, else
        numbered names).
    input_names : sequence of str, optional
        One name per input column (default: :data:`INPUT_NAMES` when there are three).
    units : mapping of str to str, optional
        Unit by channel name (default: :data:`UNITS` of the paper's names).
    """

    state_names: Sequence[str] | None = None
    input_names: Sequence[str] | None = None
    units: Mapping[str, str] | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dict of every field (None where left to the stage)."""
        return {
            "state_names": None if self.state_names is None else list(self.state_names),
            "input_names": None if self.input_names is None else list(self.input_names),
            "units": None if self.units is None else dict(self.units),
        }

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any]) -> Channels:
        """Inverse of :meth:`to_dict`; missing fields are left out, unknown ones refused."""
        return settings_from_dict(cls, raw, "channels")
