"""A run as a Tacview ACMI recording (:mod:`aftc_jsb.analysis.acmi`): the 6-DOF aircraft's
position, attitude and surfaces, the ship when there is one, and the run's events.

The ship is drawn in JSBSim's air-mass frame (where the run is exact, :mod:`aftc_jsb.carrier.
ship`): on the approach course at the deck's along-track position, heading the deck angle to
starboard of it, pitching with the deck. Its lateral offset from the landing centreline is
not modelled.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from aftc_jsb.analysis.acmi import AcmiEvent, AcmiObject, write_acmi
from aftc_jsb.analysis.figmarks import scenario_events
from aftc_jsb.errors import AftcError
from aftc_jsb.units import FT_TO_M

AIRCRAFT_ID, SHIP_ID = 0x101, 0x201
M_PER_DEG_LAT = 110_574.3  # WGS84 meridian arc per degree at the equator (JSBSim starts there)
ACMI_FILE = "flight.acmi"


def _flown(log: Any) -> np.ndarray:
    if "6dof.lat_deg" not in log:
        raise AftcError("the run has no 6-DOF trajectory: run it with acmi (track) on")
    return np.isfinite(log["6dof.lat_deg"].to_numpy())


def aircraft_object(log: Any, input_names: tuple[str, ...], rows: np.ndarray) -> AcmiObject:
    """The aircraft: geodetic position, attitude and its inputs' actuator positions."""
    col = {c: log[f"6dof.{c}"].to_numpy()[rows] for c in
           ("lat_deg", "lon_deg", "h_sl_ft", "phi_deg", "theta_deg", "psi_deg")}  # fmt: skip
    extra = {}
    for name in input_names:
        pos = log[f"6dof.pos_{name}"].to_numpy()[rows]
        extra[f"{name}_position"] = np.nan_to_num(pos, nan=float(np.nanmean(pos)))
    return AcmiObject(
        AIRCRAFT_ID, "aftc-jsb", "Air+FixedWing", col["lon_deg"], col["lat_deg"],
        col["h_sl_ft"] * FT_TO_M, col["phi_deg"], col["theta_deg"], col["psi_deg"],
        extra=extra, color="Blue",
    )  # fmt: skip


def ship_object(log: Any, ship: Any, rows: np.ndarray, aircraft: AcmiObject) -> AcmiObject:
    """The ship at its pitch axis, from the aircraft's position and the deck-frame log."""
    cg_x = log["ship.cg_x_ft"].to_numpy()[rows]
    ahead_m = (ship.pitch_axis_x_ft - cg_x) * FT_TO_M  # the pitch axis ahead of the CG
    lat = aircraft.lat_deg + ahead_m / M_PER_DEG_LAT
    heave = log["ship.deck_heave_ft"].to_numpy()[rows] * FT_TO_M
    pitch = log["ship.deck_pitch_deg"].to_numpy()[rows]
    zeros = np.zeros_like(lat)
    return AcmiObject(
        SHIP_ID, "carrier", "Sea+Watercraft", aircraft.lon_deg, lat, heave, zeros, pitch,
        zeros + ship.deck_angle_deg, color="Grey",
    )  # fmt: skip


def run_events(result: Any, t_end: float) -> list[AcmiEvent]:
    """Fault onsets, R switches, the 6-DOF's stop and the landing, within the flight."""
    events = [
        AcmiEvent(float(t), AIRCRAFT_ID, "Message", label)
        for t, label in scenario_events(result.scenario)
        if t <= t_end
    ]
    landing = result.landing
    if landing is not None and landing.get("time_s") is not None:
        kind = "Landed" if landing["outcome"] in ("trap", "bolter") else "Message"
        text = f"{landing['outcome']}: {landing['reason']}"
        events.append(AcmiEvent(min(float(landing["time_s"]), t_end), AIRCRAFT_ID, kind, text))
    stop = result.terminations.get("6dof", "")
    events.append(AcmiEvent(t_end, AIRCRAFT_ID, "Bookmark", f"6-DOF: {stop}"))
    return sorted(events, key=lambda e: e.t)


def write_run_acmi(result: Any, path: str | Path, every: int = 1) -> Path:
    """``result`` (a RunResult flown with ``track``) as an ACMI file at ``path``."""
    log = result.log
    rows = _flown(log)
    if rows.sum() < 2:
        raise AftcError("the 6-DOF flew fewer than two frames: nothing to record")
    t = log["t"].to_numpy()[rows]
    aircraft = aircraft_object(log, result.scenario.input_names, rows)
    others = []
    ship = result.scenario.ship
    if ship is not None and "ship.cg_x_ft" in log:
        ok = np.isfinite(log["ship.cg_x_ft"].to_numpy()[rows])
        if ok.all():
            others.append(ship_object(log, ship, rows, aircraft))
    t_end = float(t[-1])
    write_acmi(Path(path), t, aircraft, others, run_events(result, t_end), every=every)
    return Path(path)


def decimation_for(rate_hz: float, target_hz: float = 30.0) -> int:
    """Frames per ACMI sample for about ``target_hz`` samples a second."""
    return max(1, int(math.floor(rate_hz / target_hz)))
