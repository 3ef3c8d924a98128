"""Actuator fault models (paper eq. 17) and their injection into JSBSim and the linear plant.

Per actuator j the applied deviation is ``u_c,j = ref_j + rho_j (u_j - ref_j) + sigma_j u_d,j``
(paper eq. 17 with ``ref = 0``): loss of effectiveness ``0 < rho_j < 1, sigma_j = 0``;
outage ``rho_j = 0, sigma_j = 0``; stuck ``rho_j = 0, sigma_j = 1`` at ``u_d,j(t)``.
``ref`` is the point the fault acts about, as a deviation from trim: ``"trim"``
(``ref = 0``, the paper's linear reading: the trim deflection survives the fault)
or ``"zero"`` (``ref = -u_trim``: the fault scales the whole physical deflection,
so an outage leaves the surface at 0 deg and the throttle at 0 %).
Also JSBSim's own actuator malfunctions (hardover, float = fail_zero) and
reduced rate/position limits, on aircraft whose FCS has the fault layer.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from aftc_jsb.errors import AftcError
from aftc_jsb.jit import njit
from aftc_jsb.validate import finite, nonnegative

FAULT_KINDS = ("loss", "outage", "stuck", "hardover", "float", "rate_limit", "position_limit")
STUCK_KINDS = ("constant", "ramp", "sine", "table")
LAYER_KINDS = ("loss", "outage", "stuck")  # expressible by eq. 17 on any plant
# The keys each kind reads (besides actuator, kind, onset_s, end_s); any other is refused,
# not silently ignored.
FAULT_KEYS = {
    "loss": ("rho", "sigma"),
    "outage": ("rho", "sigma"),
    "stuck": ("rho", "sigma", "stuck"),
    "hardover": (),
    "float": (),
    "rate_limit": ("rate_limit",),
    "position_limit": ("position_limits",),
}
STUCK_KEYS = {
    "constant": ("value",),
    "ramp": ("value", "rate"),
    "sine": ("value", "amplitude", "frequency_hz"),
    "table": ("times", "values"),
}


@njit(cache=True, inline="always")
def faulted_input(u: float, ref: float, rho: float, sigma: float, u_d: float) -> float:
    """u_c = ref + rho (u - ref) + sigma u_d: eq. 17 for one actuator, about ``ref``."""
    return ref + rho * (u - ref) + sigma * u_d


@dataclass(frozen=True)
class StuckValue:
    """A time-varying stuck value ``u_d(t)`` in the input's paper units (deviation from trim)."""

    kind: str = "constant"
    value: float = 0.0
    rate: float = 0.0
    amplitude: float = 0.0
    frequency_hz: float = 0.0
    times: tuple[float, ...] = ()
    values: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in STUCK_KINDS:
            raise AftcError(f"stuck.kind must be one of {STUCK_KINDS}, not {self.kind!r}")
        for name in ("value", "rate", "amplitude", "frequency_hz"):
            finite(f"stuck.{name}", getattr(self, name))
        if self.kind == "table":
            if len(self.times) < 2 or len(self.times) != len(self.values):
                raise AftcError("stuck table needs >= 2 times and as many values")
            if any(b <= a for a, b in zip(self.times, self.times[1:], strict=False)):
                raise AftcError("stuck.times must increase strictly")

    def at(self, tau: float) -> float:
        """u_d at ``tau`` seconds after the onset."""
        if self.kind == "constant":
            return self.value
        if self.kind == "ramp":
            return self.value + self.rate * tau
        if self.kind == "sine":
            return self.value + self.amplitude * math.sin(2.0 * math.pi * self.frequency_hz * tau)
        return float(np.interp(tau, self.times, self.values))


@dataclass(frozen=True)
class ActuatorFault:
    """One fault on one actuator, active on ``onset_s <= t < end_s``."""

    actuator: str
    kind: str
    onset_s: float
    end_s: float | None = None
    rho: float | None = None
    stuck: StuckValue | None = None
    rate_limit: float | None = None
    position_limits: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise AftcError(f"fault kind must be one of {FAULT_KINDS}, not {self.kind!r}")
        nonnegative("fault onset_s", self.onset_s)
        if self.end_s is not None and not self.end_s > self.onset_s:
            raise AftcError(f"fault end_s ({self.end_s}) must be after onset_s ({self.onset_s})")
        self._check_parameters()

    def _check_parameters(self) -> None:
        k = self.kind
        if k == "loss" and not (self.rho is not None and 0.0 < self.rho < 1.0):
            raise AftcError(f"loss of effectiveness needs 0 < rho < 1, got rho = {self.rho}")
        if k in ("outage", "stuck") and self.rho not in (None, 0.0):
            raise AftcError(f"{k} has rho = 0 by eq. 17 (sigma = 1 needs rho = 0), got {self.rho}")
        if k == "stuck" and self.stuck is None:
            raise AftcError("stuck fault needs a stuck value")
        if k == "rate_limit" and not (self.rate_limit is not None and self.rate_limit > 0):
            raise AftcError(f"rate_limit fault needs a positive rate_limit, got {self.rate_limit}")
        if k == "position_limit":
            lim = self.position_limits
            if lim is None or not lim[0] < lim[1]:
                raise AftcError(f"position_limit fault needs [min, max] with min < max, got {lim}")

    @property
    def rho_sigma(self) -> tuple[float, float]:
        """(rho_j, sigma_j) while active, paper eq. 17."""
        if self.kind == "loss":
            assert self.rho is not None  # _check_parameters requires 0 < rho < 1
            return float(self.rho), 0.0
        if self.kind == "outage":
            return 0.0, 0.0
        if self.kind == "stuck":
            return 0.0, 1.0
        return 1.0, 0.0

    def active(self, t: float) -> bool:
        """Whether the fault acts at ``t``."""
        return t >= self.onset_s and (self.end_s is None or t < self.end_s)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return asdict(self)


@dataclass(frozen=True)
class FaultSet:
    """All faults of a scenario, for inputs ``input_names``; evaluates rho, sigma, u_d per frame."""

    input_names: tuple[str, ...]
    faults: tuple[ActuatorFault, ...] = ()
    reference: str = "trim"
    _by_input: tuple[tuple[ActuatorFault, ...], ...] = field(default=(), repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.reference not in ("trim", "zero"):
            raise AftcError(f"fault_reference must be 'trim' or 'zero', not {self.reference!r}")
        for f in self.faults:
            if f.actuator not in self.input_names:
                raise AftcError(
                    f"fault on actuator '{f.actuator}': the aircraft has {self.input_names}"
                )
        by = tuple(
            tuple(f for f in self.faults if f.actuator == n and f.kind in LAYER_KINDS)
            for n in self.input_names
        )
        object.__setattr__(self, "_by_input", by)
        _check_no_overlap(by, self.input_names)

    @property
    def m(self) -> int:
        """Number of inputs."""
        return len(self.input_names)

    def evaluate(self, t: float, rho: np.ndarray, sigma: np.ndarray, u_d: np.ndarray) -> None:
        """Fill rho, sigma, u_d (paper eq. 17) at time ``t``; no allocation."""
        for j, faults in enumerate(self._by_input):
            rho[j], sigma[j], u_d[j] = 1.0, 0.0, 0.0
            for f in faults:
                if f.active(t):
                    rho[j], sigma[j] = f.rho_sigma
                    if f.stuck is not None:
                        u_d[j] = f.stuck.at(t - f.onset_s)

    def apply(
        self,
        u: np.ndarray,
        ref: np.ndarray,
        rho: np.ndarray,
        sigma: np.ndarray,
        u_d: np.ndarray,
        out: np.ndarray,
    ) -> np.ndarray:
        """u_c = ref + rho (u - ref) + sigma u_d per input (eq. 17 about ``ref``), no allocation."""
        for j in range(len(out)):
            out[j] = faulted_input(u[j], ref[j], rho[j], sigma[j], u_d[j])
        return out

    def reference_deviation(self, trim_positions: Sequence[float]) -> np.ndarray:
        """``ref`` as a deviation from trim: zeros ("trim") or minus the trim position ("zero")."""
        if self.reference == "trim":
            return np.zeros(self.m)
        return -np.asarray(trim_positions, dtype=float)

    def jsbsim_only(self) -> list[ActuatorFault]:
        """Faults that only a JSBSim FCS fault layer can express (malfunctions, limits)."""
        return [f for f in self.faults if f.kind not in LAYER_KINDS]

    def onsets(self) -> list[float]:
        """Sorted onset times."""
        return sorted({f.onset_s for f in self.faults})

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"reference": self.reference, "faults": [f.to_dict() for f in self.faults]}


def _check_no_overlap(
    by_input: tuple[tuple[ActuatorFault, ...], ...], names: Sequence[str]
) -> None:
    for name, faults in zip(names, by_input, strict=True):
        spans = sorted((f.onset_s, math.inf if f.end_s is None else f.end_s) for f in faults)
        for (a0, a1), (b0, _) in zip(spans, spans[1:], strict=False):
            if b0 < a1:
                raise AftcError(
                    f"faults on actuator '{name}' overlap in time ({a0}-{a1} s and from {b0} s)"
                )


class FcsFaultLayer:
    """Writes a FaultSet into a JSBSim aircraft's FCS fault layer each frame (cached nodes).

    For aircraft without the layer only eq.-17 faults are possible; they are
    applied on the command path by the caller (``on_command_path`` is True).
    Properties are written only when their value changes.
    """

    def __init__(self, sim: Any, faults: FaultSet, trim_positions: Sequence[float]) -> None:
        profile = sim.profile
        self.faults = faults
        self.on_command_path = not profile.fault_layer
        self.ref_dev = faults.reference_deviation(trim_positions)
        self._setters: list[tuple[Any, Any, Any]] = []
        self._last = np.full((faults.m, 3), np.nan)
        self._per_unit = [ch.position_per_unit for ch in profile.inputs]
        if self.on_command_path:
            if faults.jsbsim_only():
                kinds = sorted({f.kind for f in faults.jsbsim_only()})
                raise AftcError(
                    f"faults {kinds} need an FCS fault layer; aircraft {profile.name} has none "
                    "(only loss, outage and stuck can be injected on its command path)"
                )
            return
        for j, ch in enumerate(profile.inputs):
            unit = "pct" if ch.unit == "%" else "deg"
            pre = ch.fault_prefix
            sim.set(f"{pre}/ref-{unit}", (trim_positions[j] + self.ref_dev[j]) / self._per_unit[j])
            self._setters.append(
                (
                    sim.prop(f"{pre}/rho", writable=True).set,
                    sim.prop(f"{pre}/sigma", writable=True).set,
                    sim.prop(f"{pre}/stuck-{unit}", writable=True).set,
                )
            )
        self._malfunctions = _MalfunctionSwitcher(sim, faults)

    def switch_malfunctions(self, t: float) -> None:
        """JSBSim malfunctions and reduced limits on or off as at ``t``."""
        if not self.on_command_path:
            self._malfunctions.update(t)

    def write(self, t: float, rho: np.ndarray, sigma: np.ndarray, u_d: np.ndarray) -> None:
        """Put this frame's rho, sigma, u_d into the FCS (no-op on the command path)."""
        if self.on_command_path:
            return
        last = self._last
        for j, (set_rho, set_sigma, set_stuck) in enumerate(self._setters):
            if rho[j] != last[j, 0]:
                set_rho(rho[j])
                last[j, 0] = rho[j]
            if sigma[j] != last[j, 1]:
                set_sigma(sigma[j])
                last[j, 1] = sigma[j]
            if u_d[j] != last[j, 2]:
                set_stuck(u_d[j] / self._per_unit[j])
                last[j, 2] = u_d[j]
        self._malfunctions.update(t)


class _MalfunctionSwitcher:
    """Turns JSBSim malfunctions and reduced limits on at onset and back off at the end."""

    def __init__(self, sim: Any, faults: FaultSet) -> None:
        self.sim = sim
        self.items = []
        for f in faults.jsbsim_only():
            ch = sim.profile.channel(f.actuator)
            self.items.append((f, self._settings(ch, f)))
        self.state = [False] * len(self.items)

    def _settings(self, ch: Any, f: ActuatorFault) -> dict[str, tuple[float, float]]:
        """property -> (value when active, value when not)."""
        get = self.sim.get
        if f.kind in ("hardover", "float"):
            leaf = "fail_hardover" if f.kind == "hardover" else "fail_zero"
            name = f"{ch.actuator}/malfunction/{leaf}"
            return {name: (1.0, 0.0)}
        if f.kind == "rate_limit":
            assert f.rate_limit is not None  # ActuatorFault.__post_init__ requires it
            return {ch.limits[2]: (float(f.rate_limit), get(ch.limits[2]))}
        assert f.position_limits is not None  # the one kind left: position_limit needs them
        lo, hi = f.position_limits
        return {ch.limits[0]: (lo, get(ch.limits[0])), ch.limits[1]: (hi, get(ch.limits[1]))}

    def update(self, t: float) -> None:
        """Switch each malfunction to its state at ``t``."""
        for i, (f, settings) in enumerate(self.items):
            on = f.active(t)
            if on != self.state[i]:
                for name, (active, normal) in settings.items():
                    self.sim.set(name, active if on else normal)
                self.state[i] = on
