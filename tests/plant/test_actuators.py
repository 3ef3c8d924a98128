"""The actuator model of the linear rungs against JSBSim's own actuators (property read-back)."""

from __future__ import annotations

import math

import numpy as np

from aftc_jsb.learning.bundle import ModelBundle
from aftc_jsb.plant.actuators import ACT_STATES, actuator_step, read_actuators
from aftc_jsb.plant.coords import PlantIO, paper_coordinates
from aftc_jsb.plant.trim import restore
from aftc_jsb.resources import bundle_dir


def shipped_bundle_dir(aircraft: str):
    return bundle_dir(aircraft)


def test_read_actuators_finds_the_cvf_fcs_values() -> None:
    point = ModelBundle.open(shipped_bundle_dir("cvf")).trim_point
    sim = restore(point)
    coords = paper_coordinates(point, sim.profile)
    de, dc, dp = read_actuators(sim, coords.position_trim)
    assert (de.lag_rad_s, de.rate_limit) == (30.0, 40.0)
    assert (dc.lag_rad_s, dc.rate_limit) == (40.0, 60.0)
    assert math.isinf(dp.lag_rad_s) and dp.rate_limit == 100.0
    assert de.min_dev == -33.0 - coords.position_trim[0]
    assert de.max_dev == 13.0 - coords.position_trim[0]


def test_actuator_step_reproduces_jsbsim_through_lag_rate_limit_and_clip() -> None:
    """Square waves and sines that hit every rate limit and clip: JSBSim's actuator outputs
    read back after each step equal the model's to 1e-9."""
    point = ModelBundle.open(shipped_bundle_dir("cvf")).trim_point
    sim = restore(point)
    coords = paper_coordinates(point, sim.profile)
    models = read_actuators(sim, coords.position_trim)
    io = PlantIO(sim, coords)
    t = np.arange(600) * point.dt
    U = np.stack(
        [
            8 * np.sign(np.sin(2 * np.pi * 0.7 * t)),
            15 * np.sin(2 * np.pi * 1.3 * t),
            30 * np.sign(np.sin(2 * np.pi * 0.4 * t)),
        ],
        axis=1,
    )
    applied, jsbsim_out, model_out = np.zeros(3), np.zeros_like(U), np.zeros_like(U)
    state = np.zeros((3, ACT_STATES))
    for k, u in enumerate(U):
        io.write_command(u)
        sim.run()
        jsbsim_out[k] = io.read_applied(applied)
        for j, a in enumerate(models):
            model_out[k, j] = actuator_step(
                u[j], a.lag_rad_s, a.rate_limit, a.min_dev, a.max_dev, point.dt, state[j], False
            )
    assert np.max(np.abs(jsbsim_out - model_out)) < 1e-9
    assert np.max(np.abs(np.diff(jsbsim_out[:, 0]))) > 0.3  # the rate limit acted (40 deg/s)
    assert np.max(jsbsim_out[:, 1]) >= models[1].max_dev - 1e-9  # the clip acted
