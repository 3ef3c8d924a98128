"""LinearModel to and from python-control's StateSpace."""

from __future__ import annotations

import control
import numpy as np
import pytest

from aftc_jsb.errors import AftcError
from aftc_jsb.plant.linearize import LinearModel


def _model() -> LinearModel:
    rng = np.random.default_rng(3)
    return LinearModel(
        A=rng.normal(size=(5, 5)).tolist(),
        B=rng.normal(size=(5, 3)).tolist(),
        state_names=["dv", "dalpha", "dq", "dtheta", "dh"],
        input_names=["de", "dc", "dp"],
        units={"dv": "m/s", "dalpha": "deg", "dq": "deg/s", "dtheta": "deg", "dh": "m",
               "de": "deg", "dc": "deg", "dp": "%"},
        method="random",
        trim_point={"aircraft": "cvf"},
        details={"seed": 3},
    )  # fmt: skip


def test_round_trip_keeps_matrices_and_names() -> None:
    model = _model()
    sys = model.to_statespace()
    assert isinstance(sys, control.StateSpace) and sys.isctime(strict=True)
    assert list(sys.input_labels) == model.input_names
    assert list(sys.output_labels) == list(sys.state_labels) == model.state_names
    np.testing.assert_array_equal(sys.C, np.eye(5))
    np.testing.assert_array_equal(sys.D, np.zeros((5, 3)))
    back = LinearModel.from_statespace(
        sys, method=model.method, trim_point=model.trim_point, details=model.details
    )
    assert back == model  # units default to the paper's
    np.testing.assert_allclose(np.sort_complex(sys.poles()), np.sort_complex(model.eigenvalues()))


def test_from_statespace_refuses_what_is_not_a_continuous_full_state_model() -> None:
    sys = _model().to_statespace()
    with pytest.raises(AftcError, match="continuous"):
        LinearModel.from_statespace(control.sample_system(sys, 0.01))
    with pytest.raises(AftcError, match="C = I"):
        LinearModel.from_statespace(control.ss(sys.A, sys.B, sys.C[:2], sys.D[:2]))
