"""JSBSim's integration rules: read back from JSBSim, fitted through exactly, and respected by
the learner's streams; the thrust-equivalent throttle against JSBSim's own thrust."""

from __future__ import annotations

import numpy as np
import pytest

from aftc_jsb.errors import AftcError
from aftc_jsb.learning import build_learning_data, learn, model_based_gain, relative_gain_error
from aftc_jsb.learning.settings import learner_options
from aftc_jsb.learning.synthetic import approach_aircraft, multisine, rules_simulate
from aftc_jsb.pipeline import approach_excitation, behaviour_gain, fit_streams
from aftc_jsb.plant.linearize import LinearModel
from aftc_jsb.plant.trim import restore
from aftc_jsb.sysid.excitation import generate
from aftc_jsb.sysid.integration import IntegratorScheme, learner_streams, scheme_one_step
from aftc_jsb.sysid.streams import collect, load
from aftc_jsb.sysid.structured import identify_structured, identify_through_integrators

DT = 1.0 / 120.0
Q10 = 10.0 * np.eye(5)


def _rules_data(count: int = 4, frames: int = 2400):
    A, B = approach_aircraft()
    Xs, Us = [], []
    for i in range(count):
        E = multisine(frames, 3, DT, seed=i, wmin=0.05, amp=0.5)
        x0 = np.random.default_rng(i).normal(size=5)
        s = rules_simulate(A, B, DT, E, x0=x0)
        Xs.append(s.X)
        Us.append(s.U)
    return A, B, np.vstack(Xs), np.vstack(Us), np.repeat(np.arange(count), frames)


def _imposed(A: np.ndarray, B: np.ndarray) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    return {3: (A[3], B[3]), 4: (A[4], B[4])}


def test_the_default_scheme_is_what_jsbsim_runs(cvf_trim) -> None:
    sim = restore(cvf_trim)
    assert IntegratorScheme(**sim.integrators()) == IntegratorScheme()
    sim.set("simulation/integrator/rate/translational", 4.0)
    assert sim.integrators()["translational_rate"] == 4  # read back, not remembered


def test_fit_through_the_rules_is_exact_where_a_zoh_fit_is_not() -> None:
    A, B, X, U, ep = _rules_data()
    fit = identify_through_integrators(X, U, DT, _imposed(A, B), IntegratorScheme(), episodes=ep)
    assert np.abs(fit.model.A - A).max() < 1e-10 and np.abs(fit.model.B - B).max() < 1e-10
    assert max(fit.model.residual_rms) < 1e-12
    zoh = identify_structured(X, U, DT, _imposed(A, B), episodes=ep).model
    # the attitude from the old rate: B[dalpha, de] off by dt/2 M_de (21 %)
    assert abs(zoh.B[1, 0] - B[1, 0]) == pytest.approx(DT / 2 * abs(B[2, 0]), rel=0.05)


def test_one_step_prediction_reproduces_the_rules() -> None:
    A, B, X, U, ep = _rules_data(count=2, frames=600)
    pred, nxt, now = scheme_one_step(X, U, DT, IntegratorScheme(), (A, B, np.zeros(5)), ep)
    assert np.abs(pred - nxt).max() < 1e-12 and np.abs(nxt - now).max() > 1e-4
    other = IntegratorScheme(translational_rate=1)
    pred2, *_ = scheme_one_step(X, U, DT, other, (A, B, np.zeros(5)), ep)
    assert np.abs(pred2 - nxt).max() > 1e-7


def test_the_learner_streams_bring_k_back_to_the_riccati_gain(shipped_bundle) -> None:
    jac = LinearModel.load_json(shipped_bundle / "linear_model_jacobian.json")
    A, B = jac.a, jac.b  # cvf: the rules move the learned K_t by 4 % here
    Kb = behaviour_gain(jac)
    Xs, Us = [], []
    for i in range(6):
        E = generate(approach_excitation(jac.input_names, 20.0, i, DT))
        s = rules_simulate(A, B, DT, E, Kb)
        Xs.append(s.X)
        Us.append(s.U)
    X, U, ep = np.vstack(Xs), np.vstack(Us), np.repeat(np.arange(6), len(Xs[0]))
    t = np.arange(len(X)) * DT
    K_ref = model_based_gain(A, B, Q10, np.eye(3))[0]
    errors = {}
    for label, (XX, UU) in {
        "as logged": (X, U),
        "re-expressed": learner_streams(X, U, IntegratorScheme(), ep),
    }.items():
        data = build_learning_data(t, XX, UU, learner_options(DT), episodes=ep)
        errors[label] = relative_gain_error(learn(data, Q10, np.eye(3)).K, K_ref)
    assert errors["re-expressed"] < 0.005 and errors["as logged"] > 0.02, errors


def test_unsupported_rules_are_refused_by_name() -> None:
    with pytest.raises(AftcError, match="rate/rotational = 3"):
        learner_streams(np.zeros((4, 5)), np.zeros((4, 3)), IntegratorScheme(rotational_rate=3))
    with pytest.raises(AftcError, match="= 7"):
        IntegratorScheme(translational_rate=7).weights("translational_rate")


def test_6dof_streams_fitted_through_the_rules_match_the_jacobian(shipped_bundle) -> None:
    streams = load(shipped_bundle / "streams")
    jac = LinearModel.load_json(shipped_bundle / "linear_model_jacobian.json")
    from aftc_jsb.plant.trim import TrimPoint

    point = TrimPoint.load_json(shipped_bundle / "trim_point.json")
    _, fit = fit_streams(point, jac, streams)
    A, B = fit.model.A, fit.model.B
    assert B[1, 0] == pytest.approx(jac.b[1, 0], rel=0.02)  # Z_de: the ZOH fit is 21 % low
    assert A[0, 0] == pytest.approx(jac.a[0, 0], rel=0.10)  # X_u: the ZOH fit is 66 % high
    assert B[2, 0] == pytest.approx(jac.b[2, 0], rel=0.01)
    _, X, U = streams.arrays()
    zoh = identify_structured(X, U, point.dt, {3: (A[3], B[3]), 4: (A[4], B[4])},
                              episodes=streams.episodes()).model  # fmt: skip
    assert abs(zoh.B[1, 0] / jac.b[1, 0] - 1.0) > 0.15


def test_thrust_equivalent_throttle_is_linear_in_jsbsim_thrust(cvf_trim) -> None:
    ratios: dict[str, list[float]] = {"thrust-equivalent": [], "lever": []}
    for step in (5.0, -5.0):
        E = np.zeros((61, 3))
        E[:, 2] = step
        f = collect(cvf_trim, E, reference=True).frame
        thrust = f["raw_propulsion/engine[0]/thrust-lbs"].to_numpy()
        dT = thrust[-1] - thrust[0]
        ratios["thrust-equivalent"].append(dT / f["uthr_dp"].iloc[-1])
        ratios["lever"].append(dT / (f["u_dp"] - f["uref_dp"]).iloc[-1])
    spread = {k: abs(a / b - 1.0) for k, (a, b) in ratios.items()}
    assert spread["thrust-equivalent"] < 0.03 and spread["lever"] > 0.08


@pytest.mark.parametrize("r", [1.0, 0.01])
def test_the_shipped_k_t_is_within_1_percent_of_the_jacobians_riccati_gain(
    r, shipped_bundle
) -> None:
    from aftc_jsb.learning.bundle import ModelBundle

    bundle = ModelBundle.open(shipped_bundle)
    jac = bundle.linear_model("jacobian")
    R = r * np.eye(3)
    K = bundle.gain(Q10, R).K
    assert relative_gain_error(K, model_based_gain(jac.a, jac.b, Q10, R)[0]) < 0.01
    assert np.linalg.eigvals(jac.a - jac.b @ K).real.max() < 0.0
