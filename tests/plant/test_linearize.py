"""Our Jacobian against JSBSim's own FGLinearization, and against the 6-DOF's response."""

from __future__ import annotations

import numpy as np
import pytest

from aftc_jsb.plant.linearize import LinearModel, jacobian, jsbsim_reference
from aftc_jsb.plant.trim import TrimPoint, trim

FLOOR = {"A": 1e-3, "B": 1e-3}  # entries below this magnitude (paper units) are not compared


def _rel_errors(ours: np.ndarray, ref: np.ndarray, floor: float) -> np.ndarray:
    mask = np.abs(ref) > floor
    return np.abs(ours[mask] - ref[mask]) / np.abs(ref[mask])


@pytest.fixture(scope="module")
def f4n() -> TrimPoint:
    return trim("F4N", 140.0, -3.5, 1000.0)


def test_f4n_jacobian_matches_fglinearization(f4n: TrimPoint) -> None:
    ours = jacobian(f4n, height="altitude")
    ref = jsbsim_reference(f4n)
    assert ref.input_names == ["de", "dp"]
    assert _rel_errors(ours.a, ref.a, FLOOR["A"]).max() < 0.02
    assert _rel_errors(ours.b, ref.b, FLOOR["B"]).max() < 0.02
    ev_ours = np.sort_complex(np.linalg.eigvals(ours.a))
    ev_ref = np.sort_complex(np.linalg.eigvals(ref.a))
    assert np.allclose(ev_ours, ev_ref, rtol=0.02, atol=1e-3)


def test_cvf_jacobian_shares_fglinearization_pitch_dynamics(cvf_trim: TrimPoint) -> None:
    ours = jacobian(cvf_trim, height="altitude")
    ref = jsbsim_reference(cvf_trim)
    assert _rel_errors(ours.a, ref.a, 0.01).max() < 0.02
    assert ours.b[2, 0] == pytest.approx(ref.b[2, 0], rel=0.02)  # M_de
    assert ours.b[0, 2] == pytest.approx(ref.b[0, 1], rel=0.02)  # X_dp (ref inputs: de, dp)


def test_cvf_has_plausible_short_period_and_phugoid(cvf_trim: TrimPoint) -> None:
    ev = np.linalg.eigvals(jacobian(cvf_trim).a)
    osc = sorted((e for e in ev if e.imag > 0), key=abs)
    assert len(osc) == 2
    phugoid, short = osc
    assert 1.0 < abs(short) < 3.0 and 0.3 < -short.real / abs(short) < 0.8
    assert 0.1 < abs(phugoid) < 0.3 and 0.0 < -phugoid.real / abs(phugoid) < 0.3


def test_jacobian_predicts_the_6dof_short_time_response(cvf_trim: TrimPoint) -> None:
    """A 0.5 deg stabilator step: linear (exact ZOH) vs 6-DOF over 1 s."""
    from scipy.linalg import expm

    from aftc_jsb.plant.coords import PlantIO, paper_coordinates
    from aftc_jsb.plant.sim import Simulation
    from aftc_jsb.plant.trim import restore

    model = jacobian(cvf_trim)
    sim: Simulation = restore(cvf_trim)
    io = PlantIO(sim, paper_coordinates(cvf_trim))
    dt, n = cvf_trim.dt, 120
    M = np.zeros((8, 8))
    M[:5, :5], M[:5, 5:] = model.a, model.b
    Phi = expm(M * dt)
    x_lin, x_sim, u_app = np.zeros(5), np.zeros(5), np.zeros(3)
    io.write_command(np.array([0.5, 0.0, 0.0]))
    for _ in range(n):
        sim.run()
        io.read_applied(u_app)
        x_lin = Phi[:5, :5] @ x_lin + Phi[:5, 5:] @ u_app
    io.read_state(x_sim)
    assert x_sim[2] == pytest.approx(x_lin[2], rel=0.05)  # pitch rate
    assert x_sim[1] == pytest.approx(x_lin[1], rel=0.05)  # alpha


def test_linear_model_json_round_trip(cvf_trim: TrimPoint, tmp_path) -> None:
    model = jacobian(cvf_trim)
    path = model.save_json(tmp_path / "linear_model.json")
    again = LinearModel.load_json(path)
    assert np.array_equal(again.a, model.a) and np.array_equal(again.b, model.b)
    assert again.units["dp"] == "%"
