"""Exact ZOH discretisation against scipy's cont2discrete."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import cont2discrete

from aftc_jsb.errors import AftcError
from aftc_jsb.plant.linear_plant import discretize, simulate


def test_discretize_matches_scipy() -> None:
    rng = np.random.default_rng(1)
    A, B = rng.standard_normal((5, 5)), rng.standard_normal((5, 3))
    plant = discretize(A, B, 1 / 120)
    Phi, Gamma, *_ = cont2discrete((A, B, np.eye(5), 0), 1 / 120, "zoh")
    assert np.allclose(plant.Phi, Phi, atol=1e-13) and np.allclose(plant.Gamma, Gamma, atol=1e-13)


def test_simulate_steps_the_recursion() -> None:
    plant = discretize(np.array([[-1.0]]), np.array([[1.0]]), 0.1)
    X = simulate(plant, np.array([1.0]), np.ones((3, 1)))
    expected = [1.0]
    for _ in range(3):
        expected.append(np.exp(-0.1) * expected[-1] + (1 - np.exp(-0.1)))
    assert np.allclose(X[:, 0], expected)


def test_shape_mismatch_is_refused() -> None:
    with pytest.raises(AftcError, match="A must be 5x5"):
        discretize(np.eye(4), np.ones((5, 3)), 0.01)
