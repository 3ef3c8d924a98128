"""The control-law interface and the built-in laws (users' own laws import from here).

Re-exported from :mod:`aftc_jsb.loop.law`.
"""

from aftc_jsb.loop.law import (
    DEFAULT_BOUND,
    AdaptiveLaw,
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
    "ConstantGamma",
    "ControlLaw",
    "ExpGamma",
    "LawState",
    "LqrLaw",
    "NoControl",
    "gamma_from_spec",
]
