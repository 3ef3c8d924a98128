"""The control-law interface and the built-in laws (users' own laws import from here).

The declared public API, re-exported from :mod:`aftc_jsb.loop.law` and
:mod:`aftc_jsb.loop.adaptive` (the package itself imports those modules, never this one).
"""

from aftc_jsb.loop.adaptive import AdaptiveLaw, AdaptiveSettings
from aftc_jsb.loop.law import (
    DEFAULT_BOUND,
    ConstantGamma,
    ControlLaw,
    ExpGamma,
    LawState,
    LqrLaw,
    NoControl,
    gamma_from_spec,
)

__all__ = [
    "DEFAULT_BOUND",
    "AdaptiveLaw",
    "AdaptiveSettings",
    "ConstantGamma",
    "ControlLaw",
    "ExpGamma",
    "LawState",
    "LqrLaw",
    "NoControl",
    "gamma_from_spec",
]
