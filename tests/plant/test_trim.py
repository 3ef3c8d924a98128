"""Glide-slope trim against JSBSim's own state (real JSBSim, no mocks)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from aftc_jsb.errors import AftcError
from aftc_jsb.plant.sim import Simulation
from aftc_jsb.plant.trim import TrimCondition, TrimPoint, restore, trim, trim_simulation

SPEEDS = {"cvf": (135.0, 145.0), "F4N": (135.0, 150.0), "A4": (125.0, 140.0)}
WATCH = (
    "aero/alpha-deg",
    "attitude/theta-deg",
    "velocities/vc-kts",
    "position/h-sl-ft",
    "velocities/q-rad_sec",
    "propulsion/engine/thrust-lbs",
    "fcs/elevator-pos-deg",
)


@pytest.mark.parametrize("name", sorted(SPEEDS))
@pytest.mark.parametrize("which", [0, 1])
def test_trims_on_a_minus_3_5_deg_glide_slope(name: str, which: int) -> None:
    speed = SPEEDS[name][which]
    point = trim(name, speed, -3.5, 1000.0)
    assert point.gamma_deg == pytest.approx(-3.5, abs=1e-4)
    assert point.airspeed["vc_kts"] == pytest.approx(speed, abs=1e-6)
    assert 0.0 < point.alpha_deg < 15.0
    assert max(abs(point.residuals[k]) for k in ("udot", "wdot")) < 1e-2


def test_our_aircraft_is_on_speed(cvf_trim: TrimPoint) -> None:
    assert 7.0 <= cvf_trim.alpha_deg <= 9.0
    assert cvf_trim.theta_deg == pytest.approx(cvf_trim.alpha_deg - 3.5, abs=0.01)
    assert 0.2 < cvf_trim.controls["fcs/throttle-cmd-norm[0]"] < 0.9


def test_trim_point_is_json_serialisable_and_round_trips(cvf_trim: TrimPoint, tmp_path) -> None:
    path = cvf_trim.save_json(tmp_path / "trim.json")
    raw = json.loads(path.read_text())
    for key in (
        "aircraft",
        "condition",
        "alpha_deg",
        "theta_deg",
        "gamma_deg",
        "airspeed",
        "controls",
        "dt",
        "jsbsim_version",
    ):
        assert key in raw
    assert TrimPoint.load_json(path) == cvf_trim


def test_restored_trim_point_reproduces_the_trimmed_state() -> None:
    original = Simulation("cvf")
    point = trim_simulation(original, TrimCondition(140.0, -3.5, 1000.0))
    restored = restore(TrimPoint.from_dict(json.loads(json.dumps(point.to_dict()))))
    for name in point.controls:
        assert restored.get(name) == point.controls[name]
    for name, value in point.engines.items():
        assert restored.get(name) == value
    assert restored.get("aero/alpha-deg") == pytest.approx(point.alpha_deg, abs=1e-9)
    for _ in range(600):  # 5 s side by side
        original.run()
        restored.run()
    for name in WATCH:
        assert restored.get(name) == pytest.approx(original.get(name), rel=1e-9, abs=1e-9), name


def test_two_restores_are_identical(cvf_trim: TrimPoint) -> None:
    a, b = restore(cvf_trim), restore(cvf_trim)
    for _ in range(240):
        a.run()
        b.run()
    assert [a.get(n) for n in WATCH] == [b.get(n) for n in WATCH]


@pytest.mark.parametrize("name", ["cvf", "F4N", "A4"])
def test_open_loop_holds_the_glide_slope_for_5_s(name: str) -> None:
    sim = restore(trim(name, SPEEDS[name][0], -3.5, 1000.0))
    gammas = []
    for _ in range(600):
        sim.run()
        gammas.append(sim.get("flight-path/gamma-deg"))
    assert np.max(np.abs(np.array(gammas) + 3.5)) < 0.3


def test_too_slow_names_the_condition_and_the_axis() -> None:
    with pytest.raises(AftcError, match=r"cvf at 90 kt CAS, gamma -3.5 deg.*wdot"):
        trim("cvf", 90.0, -3.5, 1000.0)


def test_too_steep_names_the_condition_and_the_axis() -> None:
    with pytest.raises(AftcError, match=r"gamma -12 deg.*failed axes .*dot"):
        trim("cvf", 140.0, -12.0, 1000.0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"speed_kt": float("nan")}, "speed_kt must be finite"),
        ({"gamma_deg": float("inf")}, "gamma_deg must be finite"),
        ({"altitude_ft": -500.0}, "altitude_ft = -500.0 is outside"),
        ({"speed_kt": 1000.0}, "speed_kt = 1000.0 is outside"),
    ],
)
def test_bad_numbers_are_refused_before_jsbsim_runs(kwargs: dict, message: str) -> None:
    with pytest.raises(AftcError, match=message):
        trim("cvf", **kwargs)
