"""The proof's candidate function (35) along logged runs."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from aftc_jsb.analysis.lyapunov import candidate_function
from aftc_jsb.learning.bundle import ModelBundle
from aftc_jsb.loop.runner import run
from aftc_jsb.plant.coords import STATE_NAMES
from aftc_jsb.scenario.parse import load_scenario


def test_v_is_the_formula_of_35_with_p_switching() -> None:
    rng = np.random.default_rng(0)
    X = rng.normal(size=(6, 5))
    k4, k5 = rng.uniform(1, 2, 6), rng.uniform(0, 3, 6)
    log = pd.DataFrame({"t": np.arange(6) * 0.5})
    for i, s in enumerate(STATE_NAMES):
        log[f"p.x_{s}"] = X[:, i]
    log["p.k4_hat"], log["p.k5_hat"] = k4, k5
    P1, P2 = np.eye(5), 2 * np.eye(5)
    trace = candidate_function(log, "p", [P1, P2], [1.0], r4=4.0, r5=8.0)
    P = [P1, P1, P2, P2, P2, P2]  # t = 0, 0.5 use P1; t >= 1 uses P2
    expect = [X[k] @ P[k] @ X[k] + (k4[k] - k4[-1]) ** 2 / 8 + (k5[k] - k5[-1]) ** 2 / 16
              for k in range(6)]  # fmt: skip
    np.testing.assert_allclose(trace.V, expect, rtol=1e-12)


def test_v_never_rises_on_the_continuous_rung_of_nominal(shipped_bundle) -> None:
    bundle = ModelBundle.open(shipped_bundle)
    sc = load_scenario("nominal")
    res = run(sc, plant="continuous", bundle=bundle)
    P = bundle.gain(np.array(sc.law.Q), np.array(sc.law.R)).P
    trace = candidate_function(res.log, "continuous", [P], [], sc.law.r4, sc.law.r5)
    assert trace.first_rise_s is None and trace.rising_fraction == 0.0
    assert trace.V[-1] < 1e-6 * trace.V[0]
    sampled = run(sc, plant="linear", bundle=bundle, rung="sampled+actuators")
    trace = candidate_function(sampled.log, "linear", [P], [], sc.law.r4, sc.law.r5)
    assert trace.first_rise_s == pytest.approx(1 / 120)  # saturation from the first frame
