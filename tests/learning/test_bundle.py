"""Model bundle naming and checks."""

from __future__ import annotations

import numpy as np
import pytest

from aftc_jsb.errors import AftcError
from aftc_jsb.learning.bundle import ModelBundle, gain_filename


def test_gain_file_names() -> None:
    assert gain_filename(10 * np.eye(5), np.eye(3)) == "K_t_Q10_R1.json"
    assert gain_filename(10 * np.eye(5), 0.01 * np.eye(3)) == "K_t_Q10_R0.01.json"
    other = gain_filename(np.diag([1.0, 2, 3, 4, 5]), np.eye(3))
    assert other.startswith("K_t_Q") and other != gain_filename(np.eye(5), np.eye(3))


def test_shipped_bundle_is_consistent(shipped_bundle) -> None:
    bundle = ModelBundle.open(shipped_bundle)
    K = bundle.gain(10 * np.eye(5), np.eye(3)).K
    A, B = bundle.linear_model("jacobian").a, bundle.linear_model("jacobian").b
    assert np.linalg.eigvals(A - B @ K).real.max() < 0


def test_missing_bundle_and_model_are_named(tmp_path, shipped_bundle) -> None:
    with pytest.raises(AftcError, match="has no trim_point.json"):
        ModelBundle.open(tmp_path)
    with pytest.raises(AftcError, match="linear model must be"):
        ModelBundle.open(shipped_bundle).linear_model("magic")
