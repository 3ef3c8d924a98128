"""The realism ladder: a scenario on every rung (continuous linear, sampled, + actuators,
+ delay, 6-DOF) and rate, the sampled-data bound, ladder.json, report.md and figures."""

from aftc_jsb.experiments.ladder.bound import (
    GainBound,
    effective_multiplier,
    gain_bound,
    min_surviving_rate,
    spectral_radius,
)
from aftc_jsb.experiments.ladder.report import write_ladder
from aftc_jsb.experiments.ladder.run import DEFAULT_RATES, LadderResult, run_ladder

__all__ = [
    "DEFAULT_RATES",
    "GainBound",
    "LadderResult",
    "effective_multiplier",
    "gain_bound",
    "min_surviving_rate",
    "run_ladder",
    "spectral_radius",
    "write_ladder",
]
