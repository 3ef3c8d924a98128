"""Loop-at-the-input gain margins (python-control) against the closed loop's own eigenvalues."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from aftc_jsb.experiments.compare import ACTUATOR_LAGS, LOOPS, SweepSettings, compare, loop_margins
from aftc_jsb.learning.bundle import ModelBundle


@pytest.fixture(scope="module")
def bundle(shipped_bundle) -> ModelBundle:
    return ModelBundle.open(shipped_bundle)


def _lagged_delayed(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Discrete plant with the stabilator and DLC lags and one frame of input delay, by hand."""
    n, m = B.shape
    rates = [ACTUATOR_LAGS["de"], ACTUATOR_LAGS["dc"]]
    N = n + 2
    M = np.zeros((N + m, N + m))
    M[:n, :n] = A
    M[:n, n : n + 2] = B[:, :2]
    M[:n, N + 2] = B[:, 2]  # the throttle has no lag
    for i, w in enumerate(rates):
        M[n + i, n + i] = -w
        M[n + i, N + i] = w
    E = expm(M * dt)
    Phi, Gam = E[:N, :N], E[:N, N:]
    # state [x, lags, u delayed one frame]; the command enters the delay line
    Phi_d = np.block([[Phi, Gam], [np.zeros((m, N)), np.zeros((m, m))]])
    Gam_d = np.vstack([np.zeros((N, m)), np.eye(m)])
    return Phi_d, Gam_d


def _radius(Phi: np.ndarray, Gam: np.ndarray, K: np.ndarray, gains: np.ndarray) -> float:
    Kz = np.hstack([K, np.zeros((K.shape[0], Phi.shape[0] - K.shape[1]))])
    return float(np.abs(np.linalg.eigvals(Phi - Gam @ np.diag(gains) @ Kz)).max())


def test_stabilator_and_simultaneous_margins_are_where_the_closed_loop_leaves_the_circle(
    bundle: ModelBundle,
) -> None:
    """R = 0.01 I on the Jacobian with the lags and the frame delay: the README's < 1.5."""
    model = bundle.linear_model("jacobian")
    K = bundle.gain(10 * np.eye(5), 0.01 * np.eye(3)).K
    dt = bundle.trim_point.dt
    res = loop_margins(model, K, "lagged", dt)
    assert res.stable
    Phi, Gam = _lagged_delayed(model.a, model.b, dt)
    assert _radius(Phi, Gam, K, np.ones(3)) < 1.0
    de = res.channels["de"].upper
    both = res.simultaneous.upper
    assert 1.0 < de < 1.5 and 1.0 < both < 1.5, (de, both)
    for k, gains in ((de, lambda k: np.array([k, 1.0, 1.0])), (both, lambda k: np.full(3, k))):
        assert _radius(Phi, Gam, K, gains(k * (1 - 1e-4))) < 1.0
        assert _radius(Phi, Gam, K, gains(k * (1 + 1e-4))) > 1.0
        assert _radius(Phi, Gam, K, gains(k)) == pytest.approx(1.0, abs=1e-5)


def test_the_continuous_lqr_loop_keeps_its_infinite_upper_margin(bundle: ModelBundle) -> None:
    model = bundle.linear_model("jacobian")
    K = bundle.gain(10 * np.eye(5), np.eye(3)).K
    res = loop_margins(model, K, "continuous", None)
    assert res.stable and math.isinf(res.simultaneous.upper)
    assert all(math.isinf(m.upper) and m.lower < 0.5 for m in res.channels.values())
    for k in (0.6, 1.0, 10.0, 100.0):  # an LQR's margins: [1/2, inf) on every channel at once
        assert np.linalg.eigvals(model.a - k * model.b @ K).real.max() < 0
    assert set(LOOPS) == {"continuous", "sampled", "lagged"}


def test_the_compare_report_prints_the_margins(bundle: ModelBundle, tmp_path: Path) -> None:
    res = compare(
        "lqr-baseline",
        SweepSettings(scales=(0.5,), figures=False, drift_baseline=False),
        out=tmp_path,
        overrides={"duration_s": 1.0},
        bundle=bundle,
    )
    report = (tmp_path / "report.md").read_text()
    assert "## Gain margins at the plant input" in report
    weights = {m.weights for m in res.margins}
    assert weights == {"Q = 10 I, R = I", "Q = 10 I, R = 0.01 I"}  # the law's and the paper's
    assert len(res.margins) == 2 * len(LOOPS)
    lagged = [m for m in res.margins if m.loop == "lagged" and m.weights.endswith("0.01 I")]
    assert f"{lagged[0].simultaneous.upper:.3g}" in report
    assert json.loads(res.paths["margins"].read_text())[0]["loop"] == "continuous"


@pytest.mark.slow
def test_integral_action_margins_use_the_augmented_gain_and_model(bundle: ModelBundle) -> None:
    """lqr-integral: the margins are those of K_aug on [[A, 0], [C, 0]] (against the loop
    built here by hand from the augmented model), labelled with the integrated state."""
    from scipy.linalg import solve_continuous_are

    from aftc_jsb.experiments.compare.margins import augmented, scenario_margins
    from aftc_jsb.scenario.parse import load_scenario

    sc = load_scenario("lqr-integral")
    rows = [r for r in scenario_margins(sc, bundle, ("jacobian",)) if "integral" in r.weights]
    assert {r.loop for r in rows} == set(LOOPS)
    cont = next(r for r in rows if r.loop == "continuous")
    assert cont.stable and "integral on dh" in cont.weights
    aug = augmented(bundle.linear_model("jacobian"), ("dh",))
    assert aug.a.shape == (6, 6) and aug.state_names[-1] == "int_dh"
    Q = sc.law.gain_weight()
    K = np.asarray(bundle.gain(Q, np.eye(3), ("dh",)).K)
    P = solve_continuous_are(aug.a, aug.b, Q, np.eye(3))
    K_care = aug.b.T @ P
    assert np.linalg.norm(K - K_care) / np.linalg.norm(K_care) < 0.05
    direct = loop_margins(aug, K, "continuous", bundle.trim_point.dt)
    assert direct.simultaneous == cont.simultaneous


def test_margins_of_a_loop_with_an_integrator_are_true_stability_boundaries(
    bundle: ModelBundle,
) -> None:
    """With integral action the loop has a pole on the boundary (z = 1); the frequency
    response crosses -1 at gains that move no closed-loop pole across it. The margins kept
    are where the closed-loop eigenvalues do cross: checked either side of each."""
    from aftc_jsb.experiments.compare.margins import augmented, closed_loop_stable, input_loop
    from aftc_jsb.scenario.parse import load_scenario

    sc = load_scenario("lqr-integral")
    aug = augmented(bundle.linear_model("jacobian"), ("dh",))
    K = np.asarray(bundle.gain(sc.law.gain_weight(), np.eye(3), ("dh",)).K)
    dt = bundle.trim_point.dt
    margins = loop_margins(aug, K, "lagged", dt)
    L = input_loop(aug, K, "lagged", dt)
    for j, name in enumerate(aug.input_names):
        m = margins.channels[name]
        assert m.lower == 0.0 and math.isfinite(m.upper)
        g = np.ones(3)
        for k, stable in ((0.3, True), (0.99 * m.upper, True), (1.01 * m.upper, False)):
            g[j] = k
            assert closed_loop_stable(L, g) is stable, (name, k)
