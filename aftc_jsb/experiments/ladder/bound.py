"""The sampled-data bound (re-exported from :mod:`aftc_jsb.loop.bound`, where the guarded
law variants use it too)."""

from aftc_jsb.loop.bound import (
    GainBound,
    effective_multiplier,
    gain_bound,
    min_surviving_rate,
    spectral_radius,
)

__all__ = [
    "GainBound",
    "effective_multiplier",
    "gain_bound",
    "min_surviving_rate",
    "spectral_radius",
]
