"""Paper coordinates: zero at trim, physical initial deviations, read back from JSBSim."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aftc_jsb.errors import AftcError
from aftc_jsb.plant.coords import PlantIO, paper_coordinates, set_initial_deviation
from aftc_jsb.plant.trim import TrimPoint, restore

PAPER_X0 = np.array([0.7, -1.0, 0.8, 1.2, 1.3])


def test_state_and_applied_input_are_zero_at_trim(cvf_trim: TrimPoint) -> None:
    sim = restore(cvf_trim)
    io = PlantIO(sim, paper_coordinates(cvf_trim))
    assert np.allclose(io.read_state(np.zeros(5)), 0.0, atol=1e-9)
    assert np.allclose(io.read_applied(np.zeros(3)), 0.0, atol=1e-9)


def test_initial_deviation_is_set_physically(cvf_trim: TrimPoint) -> None:
    sim = restore(cvf_trim)
    coords = paper_coordinates(cvf_trim)
    set_initial_deviation(sim, coords, cvf_trim, PAPER_X0)
    x = PlantIO(sim, coords).read_state(np.zeros(5))
    assert np.allclose(x, PAPER_X0, atol=1e-9)
    # the same deviation seen through raw JSBSim properties, converted by hand
    assert sim.get("velocities/vt-fps") * 0.3048 == pytest.approx(coords.vt0_mps + 0.7)
    assert sim.get("aero/alpha-deg") == pytest.approx(cvf_trim.alpha_deg - 1.0)
    assert math.degrees(sim.get("velocities/q-rad_sec")) == pytest.approx(0.8)


def test_height_error_is_from_the_glide_path_not_the_trim_altitude(cvf_trim: TrimPoint) -> None:
    sim = restore(cvf_trim)
    io = PlantIO(sim, paper_coordinates(cvf_trim))
    for _ in range(1200):  # 10 s open loop: the aircraft descends ~45 m along the path
        sim.run()
    x = io.read_state(np.zeros(5))
    descent = cvf_trim.state["position/h-sl-ft"] * 0.3048 - sim.get("position/h-sl-ft") * 0.3048
    assert descent > 30.0
    assert abs(x[4]) < 0.2 * descent


def test_commands_reach_the_fcs_in_paper_units(cvf_trim: TrimPoint) -> None:
    sim = restore(cvf_trim)
    io = PlantIO(sim, paper_coordinates(cvf_trim))
    io.write_command(np.array([1.5, -2.0, 3.0]))
    assert sim.get("fcs/aftc/de-cmd-deg") == 1.5
    assert sim.get("fcs/elevator/cmd-deg") == pytest.approx(cvf_trim.positions["de"], abs=1e-9)
    for _ in range(240):  # 2 s: actuators settle on the new command
        sim.run()
    u = io.read_applied(np.zeros(3))
    assert np.allclose(u, [1.5, -2.0, 3.0], atol=1e-6)


def test_stock_aircraft_throttle_command_adds_to_the_trim_throttle() -> None:
    from aftc_jsb.plant.trim import trim

    point = trim("F4N")
    coords = paper_coordinates(point)
    assert coords.input_names == ("de", "dp")
    values = dict(coords.command_values(np.array([0.0, 5.0])))
    assert values["fcs/throttle-cmd-norm[1]"] == pytest.approx(
        point.controls["fcs/throttle-cmd-norm[1]"] + 0.05
    )


def test_wrong_sized_or_non_finite_vectors_are_refused(cvf_trim: TrimPoint) -> None:
    coords = paper_coordinates(cvf_trim)
    with pytest.raises(AftcError, match="x must have 5 entries"):
        coords.initial_condition(np.zeros(4))
    with pytest.raises(AftcError, match="u must be finite"):
        coords.command_values(np.array([0.0, np.nan, 0.0]))
