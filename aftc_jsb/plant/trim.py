"""Glide-slope trim: a JSON-serialisable trim point that restores a fresh simulation exactly."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from aftc_jsb import __version__
from aftc_jsb.atomic import write_json_atomic
from aftc_jsb.errors import AftcError
from aftc_jsb.plant.sim import (
    DEFAULT_DT,
    JSBSIM_VERSION,
    AircraftProfile,
    Simulation,
    TrimFailedError,
    check_finite,
    load_profile,
)
from aftc_jsb.units import FT_TO_M

# Residual accelerations JSBSim's trim drives to zero, and what each one says.
_AXIS_MEANING = {
    "udot": "udot (speed axis: throttle could not balance drag and gravity)",
    "wdot": "wdot (lift axis: alpha could not give the lift needed)",
    "qdot": "qdot (pitch axis: the stabilator could not balance the pitching moment)",
    "vdot": "vdot (side-force axis)",
    "pdot": "pdot (roll axis)",
    "rdot": "rdot (yaw axis)",
}
_AXIS_SCALE = {"udot": 1.0, "vdot": 1.0, "wdot": 1.0, "pdot": 0.01, "qdot": 0.01, "rdot": 0.01}
SPEED_RANGE_KT = (60.0, 400.0)
GAMMA_RANGE_DEG = (-15.0, 15.0)
ALTITUDE_RANGE_FT = (50.0, 40000.0)


@dataclass(frozen=True)
class TrimCondition:
    """What was asked for: calibrated airspeed, flight-path angle, altitude."""

    speed_kt: float
    gamma_deg: float
    altitude_ft: float
    mode: str = "full"


@dataclass(frozen=True)
class TrimPoint:
    """A trimmed flight condition, plain data; ``restore`` rebuilds the simulation from it."""

    aircraft: str
    condition: TrimCondition
    alpha_deg: float
    theta_deg: float
    gamma_deg: float
    airspeed: dict[str, float]
    controls: dict[str, float]
    positions: dict[str, float]
    state: dict[str, float]
    engines: dict[str, float]
    dt: float
    jsbsim_version: str
    aftc_jsb_version: str
    residuals: dict[str, float] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    # The path dh is measured from (plant.coords): None = the trimmed flight path; with a
    # ship its stabilised glide slope, whose reference point moves at path_speed_mps.
    path_gamma_deg: float | None = None
    path_speed_mps: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict."""
        return asdict(self)

    @classmethod
    def from_dict(cls, raw: dict[str, Any]) -> TrimPoint:
        """Inverse of :meth:`to_dict`; refuses incomplete input with the missing key."""
        try:
            cond = TrimCondition(**raw["condition"])
            fields = {k: raw[k] for k in cls.__dataclass_fields__ if k != "condition" and k in raw}
            return cls(condition=cond, **fields)
        except (KeyError, TypeError) as exc:
            raise AftcError(f"not a trim point: {exc}") from None

    def save_json(self, path: str | Path) -> Path:
        """Write atomically as JSON."""
        return write_json_atomic(path, self.to_dict())

    @classmethod
    def load_json(cls, path: str | Path) -> TrimPoint:
        """Read a trim point written by :meth:`save_json`."""
        try:
            raw = json.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise AftcError(f"cannot read trim point {path}: {exc}") from None
        return cls.from_dict(raw)

    def snapshot(self) -> dict[str, dict[str, float]]:
        """The simulator-level state this trim point holds."""
        return {"state": self.state, "controls": self.controls, "engines": self.engines}


def validate_condition(speed_kt: float, gamma_deg: float, altitude_ft: float) -> None:
    """Refuse non-finite or out-of-envelope trim requests, naming the value."""
    for name, value, (lo, hi) in (
        ("speed_kt", speed_kt, SPEED_RANGE_KT),
        ("gamma_deg", gamma_deg, GAMMA_RANGE_DEG),
        ("altitude_ft", altitude_ft, ALTITUDE_RANGE_FT),
    ):
        check_finite(name, value)
        if not lo <= value <= hi:
            raise AftcError(f"{name} = {value} is outside the trim envelope [{lo}, {hi}]")


def trim(
    aircraft: str | AircraftProfile = "cvf",
    speed_kt: float | None = None,
    gamma_deg: float | None = None,
    altitude_ft: float | None = None,
    dt: float = DEFAULT_DT,
    mode: str = "full",
) -> TrimPoint:
    """Trim on a straight glide path at calibrated airspeed ``speed_kt``; return the trim point."""
    profile = load_profile(aircraft) if isinstance(aircraft, str) else aircraft
    speed_kt = profile.approach.get("speed_kt", 140.0) if speed_kt is None else speed_kt
    gamma_deg = profile.approach.get("gamma_deg", -3.5) if gamma_deg is None else gamma_deg
    altitude_ft = (
        profile.approach.get("altitude_ft", 1000.0) if altitude_ft is None else altitude_ft
    )
    validate_condition(speed_kt, gamma_deg, altitude_ft)
    cond = TrimCondition(float(speed_kt), float(gamma_deg), float(altitude_ft), mode)
    return trim_simulation(Simulation(profile, dt=dt), cond)


def trim_simulation(sim: Simulation, cond: TrimCondition) -> TrimPoint:
    """Trim ``sim`` in place at ``cond`` and return its trim point."""
    _set_trim_ic(sim, cond)
    try:
        sim.jsbsim_trim(cond.mode)
    except TrimFailedError as exc:
        raise AftcError(_trim_failure_message(sim.profile, cond, exc)) from None
    point = _trim_point(sim, cond)
    _check_trim_point(sim.profile, cond, point)
    return point


def _set_trim_ic(sim: Simulation, cond: TrimCondition) -> None:
    sim.set("ic/h-sl-ft", cond.altitude_ft)
    sim.set("ic/vc-kts", cond.speed_kt)
    sim.set("ic/gamma-deg", cond.gamma_deg)
    sim.set("ic/psi-true-deg", 0.0)
    sim.set("ic/phi-deg", 0.0)
    sim.set("ic/beta-deg", 0.0)
    sim.start_engines()
    sim.run_ic()


def _trim_failure_message(
    profile: AircraftProfile, cond: TrimCondition, exc: TrimFailedError
) -> str:
    where = (
        f"cannot trim {profile.name} at {cond.speed_kt:g} kt CAS, gamma {cond.gamma_deg:g} deg, "
        f"{cond.altitude_ft:g} ft"
    )
    if not exc.failed_axes:
        worst = max(exc.residuals, key=lambda k: abs(exc.residuals[k]) / _AXIS_SCALE[k])
        return f"{where}: {_AXIS_MEANING[worst]} did not converge"
    parsed = [_parse_axis_line(line) for line in exc.failed_axes]
    axes = ", ".join(f"{axis} ({control} = {value})" for control, value, axis in parsed)
    return f"{where}: failed axes {axes}{_diagnosis(parsed)}"


def _parse_axis_line(line: str) -> tuple[str, str, str]:
    """'Angle of Attack : 20 wdot : 1.89e+01 ...' -> ('Angle of Attack', '20', 'wdot')."""
    control, _, rest = line.partition(" : ")
    words = rest.split()
    return control.strip(), words[0] if words else "?", words[1] if len(words) > 1 else "?"


def _diagnosis(parsed: list[tuple[str, str, str]]) -> str:
    values = {control: value for control, value, _ in parsed}
    if values.get("Throttle") in ("0", "0.0"):
        return ": the throttle reached idle (too steep)"
    if values.get("Throttle") in ("1", "1.0"):
        return ": the throttle reached full power (too slow or too shallow)"
    if values.get("Angle of Attack") == "20":
        return ": alpha reached the trim limit (too slow)"
    return ""


def _trim_point(sim: Simulation, cond: TrimCondition) -> TrimPoint:
    snap = sim.snapshot()
    positions = {ch.name: sim.get(ch.position) * ch.position_per_unit for ch in sim.profile.inputs}
    vt_fps = sim.get("velocities/vt-fps")
    airspeed = {
        "vc_kts": sim.get("velocities/vc-kts"),
        "vt_fps": vt_fps,
        "vt_mps": vt_fps * FT_TO_M,
        "mach": sim.get("velocities/mach"),
    }
    units = {ch.name: ch.unit for ch in sim.profile.inputs}
    return TrimPoint(
        aircraft=sim.profile.name,
        condition=cond,
        alpha_deg=sim.get("aero/alpha-deg"),
        theta_deg=sim.get("attitude/theta-deg"),
        gamma_deg=sim.get("flight-path/gamma-deg"),
        airspeed=airspeed,
        controls=snap["controls"],
        positions=positions,
        state=snap["state"],
        engines=snap["engines"],
        dt=sim.dt,
        jsbsim_version=JSBSIM_VERSION,
        aftc_jsb_version=__version__,
        residuals=sim.accelerations(),
        units={
            "positions": ", ".join(f"{k}: {v}" for k, v in units.items()),
            "angles": "deg",
            "state": "JSBSim units (ft, ft/s, rad)",
        },
    )


def _check_trim_point(profile: AircraftProfile, cond: TrimCondition, point: TrimPoint) -> None:
    where = f"{profile.name} at {cond.speed_kt:g} kt CAS, gamma {cond.gamma_deg:g} deg"
    if point.alpha_deg > profile.alpha_max_deg:
        raise AftcError(
            f"cannot trim {where}: alpha {point.alpha_deg:.1f} deg exceeds the aircraft's "
            f"limit {profile.alpha_max_deg:g} deg (too slow)"
        )
    if abs(point.gamma_deg - cond.gamma_deg) > 0.05 or not math.isfinite(point.alpha_deg):
        raise AftcError(f"cannot trim {where}: trim ended at gamma {point.gamma_deg:.2f} deg")
    throttles = [v for k, v in point.controls.items() if k.startswith("fcs/throttle-cmd-norm")]
    if throttles and (max(throttles) >= 0.999 or min(throttles) <= 1e-3):
        side = "full power (too slow or too shallow)" if max(throttles) >= 0.999 else "idle"
        raise AftcError(f"cannot trim {where}: the throttle saturates at {side}")


def restore(point: TrimPoint, dt: float | None = None) -> Simulation:
    """A fresh simulation in the trim point's exact state."""
    if dt is not None and abs(dt - point.dt) > 1e-15:
        raise AftcError(f"trim point was made at dt = {point.dt}; asked for dt = {dt}")
    sim = Simulation(point.aircraft, dt=point.dt)
    sim.restore(point.snapshot())
    return sim


@dataclass(frozen=True)
class TrimSchedule:
    """Trim along the glide path: offsets of the local trim from the first one, paper units.

    The glide-slope trim is not an equilibrium of the descending 6-DOF (density
    and thrust change with altitude, the terms the paper drops from (8)-(10)).
    Re-trimming at points along the path and measuring x and u from the local
    trim removes that slow drift to first order. Rows are uniformly spaced in
    along-track distance; columns: dv (m/s), dalpha, dtheta (deg), then each input.
    """

    distance_m: tuple[float, ...]
    dv: tuple[float, ...]
    dalpha: tuple[float, ...]
    dtheta: tuple[float, ...]
    inputs: dict[str, tuple[float, ...]]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return asdict(self)


def trim_schedule(point: TrimPoint, distance_m: float, n_points: int = 9) -> TrimSchedule:
    """Re-trim at ``n_points`` positions over ``distance_m`` of the glide path below ``point``."""
    if not (distance_m > 0 and n_points >= 2):
        raise AftcError("trim schedule needs a positive distance and at least 2 points")
    cond = point.condition
    h0 = point.state["position/h-sl-ft"]
    tan_g = math.tan(math.radians(point.gamma_deg))
    dist = [distance_m * i / (n_points - 1) for i in range(n_points)]
    rows = []
    for s in dist:
        alt = h0 + s * tan_g / FT_TO_M
        local = (
            trim(point.aircraft, cond.speed_kt, cond.gamma_deg, alt, dt=point.dt, mode=cond.mode)
            if s > 0
            else point
        )
        rows.append(local)
    return TrimSchedule(
        distance_m=tuple(dist),
        dv=tuple(p.airspeed["vt_mps"] - point.airspeed["vt_mps"] for p in rows),
        dalpha=tuple(p.alpha_deg - point.alpha_deg for p in rows),
        dtheta=tuple(p.theta_deg - point.theta_deg for p in rows),
        inputs={
            k: tuple(p.positions[k] - point.positions[k] for p in rows) for k in point.positions
        },
    )
