"""The aircraft's actuators as JSBSim models them, read from its FCS, for the linear rungs
of the realism ladder.

JSBSim's ``<actuator>`` (FGActuator::Run, JSBSim 1.3): the input passes a first-order lag
(Tustin: out = ca (in + in_prev) + cb out_prev, ca = dt lag / (2 + dt lag),
cb = (2 - dt lag) / (2 + dt lag)), then a rate limit against the previous rate-limited
value, then the clip to [min, max]; the lag and rate-limit states are the values before
the clip. :func:`actuator_step` is that sequence, in the paper's deviation units, written
once for the compiled frame; :func:`read_actuators` reads each channel's lag, rate limit
and clip values from the aircraft's XML and current property values, so the model cannot
disagree with the aircraft.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from aftc_jsb.errors import AftcError
from aftc_jsb.jit import njit
from aftc_jsb.plant.sim import InputChannel, Simulation

# actuator state vector (per input): lag input/output and rate-limit output of the last frame
ACT_LAG_IN, ACT_LAG_OUT, ACT_RATE_OUT = 0, 1, 2
ACT_STATES = 3


@dataclass(frozen=True)
class ActuatorModel:
    """One channel's actuator in paper units (deviations from trim for the clip)."""

    name: str
    lag_rad_s: float  # inf: no lag
    rate_limit: float  # paper units per second; inf: none
    min_dev: float  # clip, as a deviation from the trim position; -inf: none
    max_dev: float
    source: str  # the XML element it was read from

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (infinities as strings)."""
        return {k: (str(v) if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in asdict(self).items()}  # fmt: skip


@njit(cache=True, inline="always")
def actuator_step(
    u: float,
    lag: float,
    rate: float,
    lo: float,
    hi: float,
    dt: float,
    state: np.ndarray,
    first: bool,
) -> float:
    """One frame of a JSBSim actuator: lag, rate limit, clip. ``state`` (ACT_* layout) holds
    the previous lag input/output and rate-limit output and is updated; ``first``: the
    actuator's first frame (JSBSim passes the input through while not initialised)."""
    out = u
    if math.isfinite(lag):
        if not first:
            ca = dt * lag / (2.0 + dt * lag)
            cb = (2.0 - dt * lag) / (2.0 + dt * lag)
            out = ca * (u + state[ACT_LAG_IN]) + cb * state[ACT_LAG_OUT]
        state[ACT_LAG_IN] = u
        state[ACT_LAG_OUT] = out
    if math.isfinite(rate):
        if not first:
            prev = state[ACT_RATE_OUT]
            out = min(max(out, prev - rate * dt), prev + rate * dt)
        state[ACT_RATE_OUT] = out
    return min(max(out, lo), hi)


def read_actuators(sim: Simulation, position_trim: tuple[float, ...]) -> tuple[ActuatorModel, ...]:
    """Every input channel's actuator, from the aircraft XML and the simulation's values."""
    root = ET.parse(sim.model_file()).getroot()
    elements = {el.get("name", ""): el for el in root.iter("actuator")}
    models = []
    for ch, trim in zip(sim.profile.inputs, position_trim, strict=True):
        models.append(_channel_actuator(sim, ch, trim, elements))
    return tuple(models)


def _channel_actuator(
    sim: Simulation, ch: InputChannel, trim: float, elements: dict[str, ET.Element]
) -> ActuatorModel:
    """The actuator behind ``ch``; an ideal one where the FCS has none (stock aircraft)."""
    lo, hi = _limits(sim, ch)
    if ch.actuator is None:
        return ActuatorModel(ch.name, math.inf, math.inf, lo - trim, hi - trim, "none (ideal)")
    el = elements.get(ch.actuator)
    if el is None:
        raise AftcError(f'{sim.model_file()}: no <actuator name="{ch.actuator}"> for {ch.name}')
    scale = ch.position_per_unit
    lag = _value(sim, el, "lag", math.inf)
    rate = _value(sim, el, "rate_limit", math.inf) * scale
    clip = el.find("clipto")
    if clip is not None:
        lo = _value(sim, clip, "min", -math.inf) * scale
        hi = _value(sim, clip, "max", math.inf) * scale
    return ActuatorModel(ch.name, lag, abs(rate), lo - trim, hi - trim, ch.actuator)


def _limits(sim: Simulation, ch: InputChannel) -> tuple[float, float]:
    if len(ch.limits) >= 2:
        return sim.get(ch.limits[0]) * ch.position_per_unit, sim.get(
            ch.limits[1]
        ) * ch.position_per_unit
    return -math.inf, math.inf


def _value(sim: Simulation, parent: ET.Element, tag: str, default: float) -> float:
    """A number or a property name in ``<tag>``, resolved now; ``default`` when absent."""
    el = parent.find(tag)
    text = "" if el is None else (el.text or "").strip()
    if not text:
        return default
    try:
        return float(text)
    except ValueError:
        sign = -1.0 if text.startswith("-") else 1.0
        return sign * sim.get(text.lstrip("-"))
