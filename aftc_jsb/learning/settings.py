"""Tuning of the two learners (VI, PI) of K_t, and how their data are built from streams:
validated, JSON-serialisable dataclasses (``LearnSettings``, ``DataOptions``); the data
options the learner is given for logged streams (:data:`LEARNER`)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from aftc_jsb.errors import AftcError
from aftc_jsb.validate import SettingsRecord, check_keys, finite, integer, positive

METHODS = ("vi", "pi")
QUADRATURES = ("corrected", "trapezoid")  # of the learning integrals (DataOptions)
WINDOWS = ("box", "smooth")
# The range of every LQ weight (each diagonal entry of Q and R, and the weight of z) learning
# accepts: the ratio of any two weights then stays within 1e16, about 1 / eps of double
# precision (2.2e-16); past it the Riccati equation (19) (its Hamiltonian holds Q beside
# B R^-1 B^T) and the learner's least squares for P_t cannot resolve the smaller one.
WEIGHT_BOUNDS = (1e-8, 1e8)
WEIGHT_WHY = (
    "past it two weights' ratio can pass 1e16 ~ 1/eps of double precision and the Riccati "
    "equation (19) and the learner lose the smaller weight"
)
# today's learn() keywords that now name a per-method field
_PER_METHOD = ("tol", "max_iter")


@dataclass(frozen=True)
class LearnSettings:
    """Stopping rules and step control of value iteration (VI) and policy iteration (PI).

    VI: eps_k = safety * e(P_k) * (1 + k/decay_k0)^-decay_alpha, e(P_k) refreshed every
    ``refresh`` steps; |P_k| > p_bound (None: 1e8 (1 + |Q|)) resets P_k to P_0.  Stops when the
    estimated error is <= vi_tol |P_k|.  PI: stops when |P_k - P_k-1| <= pi_tol |P_k|; refuses a
    growth of P_k beyond mono_rtol |P_k| (not monotone, so K_0 is not stabilising).
    """

    vi_tol: float = 1e-11
    vi_max_iter: int = 20000
    pi_tol: float = 1e-12
    pi_max_iter: int = 50
    safety: float = 0.9
    decay_k0: float = 2000.0
    decay_alpha: float = 0.51
    p_bound: float | None = None
    refresh: int = 10
    mono_rtol: float = 1e-4

    def __post_init__(self) -> None:
        """Refuse values outside each field's range (one AftcError naming the field)."""
        for name in ("vi_tol", "pi_tol", "safety", "decay_k0", "mono_rtol"):
            positive(name, getattr(self, name))
        for name in ("vi_max_iter", "pi_max_iter", "refresh"):
            integer(name, getattr(self, name), minimum=1)
        alpha = finite("decay_alpha", self.decay_alpha)
        if not 0.5 < alpha <= 1.0:
            raise AftcError(
                f"decay_alpha must be in (0.5, 1] (sum eps_k = inf, sum eps_k^2 < inf), got {alpha}"
            )
        if self.p_bound is not None:
            positive("p_bound", self.p_bound)

    def tol(self, method: str) -> float:
        """The stopping tolerance of ``method`` ("vi" or "pi")."""
        return float(getattr(self, f"{check_method(method)}_tol"))

    def max_iter(self, method: str) -> int:
        """The iteration limit of ``method`` ("vi" or "pi")."""
        return int(getattr(self, f"{check_method(method)}_max_iter"))

    def replace(self, method: str = "vi", **changes: Any) -> LearnSettings:
        """A validated copy with ``changes``; ``tol`` and ``max_iter`` mean ``method``'s."""
        renamed = {
            (f"{check_method(method)}_{k}" if k in _PER_METHOD else k): v
            for k, v in changes.items()
        }
        check_keys("learn settings", renamed, self.to_dict())
        return dataclasses.replace(self, **renamed)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dict of every field."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> LearnSettings:
        """Inverse of to_dict(); missing fields take their defaults, unknown ones are refused."""
        if not isinstance(d, Mapping):
            raise AftcError(f"learn settings must be a table, got {type(d).__name__}")
        check_keys("learn settings", d, [f.name for f in dataclasses.fields(cls)])
        return cls(**d)


def check_weight(name: str, value: float) -> float:
    """One LQ weight (a diagonal entry of Q or R): finite and inside :data:`WEIGHT_BOUNDS`.

    Parameters
    ----------
    name : str
        How the message names the weight (e.g. ``--r (R)``).
    value : float
        The weight.

    Returns
    -------
    float
        ``value``, else one AftcError naming ``name``, the range and why.
    """
    lo, hi = WEIGHT_BOUNDS
    if not (math.isfinite(value) and lo <= value <= hi):
        raise AftcError(f"{name} = {value:g} must be finite and in [{lo:g}, {hi:g}] ({WEIGHT_WHY})")
    return value


def check_method(method: Any) -> str:
    """``method`` if it is one of METHODS, else one AftcError."""
    if method not in METHODS:
        raise AftcError(f"method must be 'vi' or 'pi', got {method!r}")
    return str(method)


@dataclass(frozen=True)
class DataOptions(SettingsRecord):
    """How the learning data of (19)-(21) are built from streams (``build_learning_data``).

    Parameters
    ----------
    window : {"box", "smooth"}
        Sharp intervals, dxx from the end samples (Jiang & Jiang); or sin^2-modulated windows
        (default twice as long, overlapping by 3/4), 10-30x less sensitive to measurement
        noise.
    quadrature : {"corrected", "trapezoid"}
        The integrals: trapezoid (error O(h^2)), or with the O(h^2) term removed
        (:mod:`aftc_jsb.learning.quadrature`); with noisy streams and the smooth window prefer
        the trapezoid (the corrected quadrature's nuisance regressor then fits noise).
    interval_frames : int, optional
        Frames per interval (default: at least 60 intervals and twice the unknown count).
    stride_frames : int, optional
        Frames from one interval's start to the next (default: back to back; smaller strides
        overlap the intervals, which averages endpoint noise).
    affine : bool
        Fit a constant offset d in x' = A x + B u + d (the int x dt columns).
    rank_rtol : float
        Relative singular-value threshold of the regressor's rank check.
    """

    window: str = "box"
    quadrature: str = "corrected"
    interval_frames: int | None = None
    stride_frames: int | None = None
    affine: bool = True
    rank_rtol: float = 1e-8

    def __post_init__(self) -> None:
        """Refuse an unknown window or quadrature, or a rank_rtol <= 0 (one AftcError)."""
        if self.quadrature not in QUADRATURES:
            raise AftcError(f"quadrature must be one of {QUADRATURES}, got {self.quadrature!r}")
        if self.window not in WINDOWS:
            raise AftcError(f"window must be one of {WINDOWS}, got {self.window!r}")
        positive("rank_rtol", self.rank_rtol)

    def changes(self) -> dict[str, Any]:
        """The fields that differ from the defaults, in field order (as results record them)."""
        default = DataOptions()
        return {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if getattr(self, f.name) != getattr(default, f.name)
        }

    WHAT: ClassVar[str] = "learning data options"  # how a refusal of its table names it


# Learner settings measured best on cvf streams (benchmarks/bench_learning_6dof.py): a smooth
# window with trapezoid quadrature over 0.4 s intervals (1.6 % gain error for R = I, 1.1 % for
# R = 0.01 I, against 5.8 % and 10.4 % with the box window and automatic intervals).
LEARNER_INTERVAL_FRAMES = 48  # at plant.sim.DEFAULT_DT (120 Hz)
LEARNER = DataOptions(
    window="smooth", quadrature="trapezoid", interval_frames=LEARNER_INTERVAL_FRAMES
)


def learner_options(dt: float) -> DataOptions:
    """:data:`LEARNER` with its interval kept at the same length in seconds at frame time
    ``dt`` (the options of ``build_learning_data`` for streams logged at ``dt``)."""
    from aftc_jsb.plant.sim import DEFAULT_DT

    frames = max(int(round(LEARNER_INTERVAL_FRAMES * DEFAULT_DT / dt)), 2)
    return dataclasses.replace(LEARNER, interval_frames=frames)
