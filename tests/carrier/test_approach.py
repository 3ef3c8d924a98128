"""The linear reference on the deck: its states mapped through the 6-DOF's hook and deck
geometry (carrier.approach.linear_reference_track), checked against the 6-DOF's own track."""

from __future__ import annotations

import numpy as np
import pytest

from aftc_jsb.carrier.approach import linear_reference_track
from aftc_jsb.loop.runner import prepare_loop, run
from aftc_jsb.scenario.parse import load_scenario


def test_the_mapping_reproduces_the_6dof_hook_track_from_its_own_states() -> None:
    """Fed the 6-DOF's x (no air wake: air mass and ground frame agree), the linearised path
    kinematics give back the hook track the 6-DOF measured, to a fraction of a foot."""
    loop = prepare_loop(load_scenario("carrier-paper-faults"), plant="both")
    log = loop.log.frame(loop.run())
    own = log.drop(columns=[c for c in log if c.startswith("linear.x_")])
    own = own.rename(columns=lambda c: c.replace("6dof.", "linear.") if "6dof.x_" in c else c)
    track = linear_reference_track(
        own, loop.ship.SH, loop.six.coords, loop.six.point_gamma_deg, 780.0
    )
    measured = np.isfinite(log["ship.hook_x_ft"].to_numpy()).sum() - 1
    n = min(track.t.size, measured)
    dx = track.hook_x_ft[:n] - log["ship.hook_x_ft"].to_numpy()[:n]
    dz = track.hook_z_ft[:n] - log["ship.hook_z_ft"].to_numpy()[:n]
    assert np.max(np.abs(dx)) < 0.5
    assert np.max(np.abs(dz)) < 0.05


def test_the_linear_reference_at_trim_lands_on_the_intended_point() -> None:
    res = run(load_scenario("carrier-nominal"), plant="both")
    linear = res.landing_linear
    assert linear["outcome"] == "trap"
    assert linear["touchdown_from_ramp_ft"] == pytest.approx(230.0, abs=0.01)
    assert linear["glide_slope_rms_last_15s_ft"] < 1e-6
    assert res.landing["touchdown_from_ramp_ft"] != linear["touchdown_from_ramp_ft"]
