"""Longitudinal modes: listing, naming (short period, phugoid, height), matching two models."""

from __future__ import annotations

import numpy as np
import pytest
from test_identify import PH_WN, PH_ZETA, SP_WN, SP_ZETA, _approach

from aftc_jsb.errors import AftcError
from aftc_jsb.sysid.modes import classify_longitudinal_modes, compare_eigenvalues, modes


def test_modes_and_classification_of_constructed_system() -> None:
    A, _ = _approach()
    listed = modes(A)
    assert [md["kind"] for md in listed] == ["oscillatory", "oscillatory", "real"]
    assert listed[0]["wn_rad_s"] == pytest.approx(SP_WN)
    assert listed[0]["period_s"] == pytest.approx(2 * np.pi / (SP_WN * np.sqrt(1 - SP_ZETA**2)))
    assert listed[2]["time_constant_s"] == np.inf and listed[2]["zeta"] is None
    cls = classify_longitudinal_modes(A)
    sp, ph = cls["short_period"], cls["phugoid"]
    assert sp["wn_rad_s"] == pytest.approx(SP_WN) and sp["zeta"] == pytest.approx(SP_ZETA)
    assert ph["wn_rad_s"] == pytest.approx(PH_WN) and ph["zeta"] == pytest.approx(PH_ZETA)
    assert ph["period_s"] == pytest.approx(2 * np.pi / (PH_WN * np.sqrt(1 - PH_ZETA**2)))
    assert abs(cls["height"]["eigenvalues"][0]) < 1e-12 and cls["other"] == []


def test_split_phugoid_is_reported_as_two_real_roots() -> None:
    A, _ = _approach(phugoid=np.diag([-0.05, -0.3]))
    cls = classify_longitudinal_modes(A)
    assert cls["short_period"]["wn_rad_s"] == pytest.approx(SP_WN)
    ph = cls["phugoid"]
    assert ph["kind"] == "phugoid (real)"
    assert sorted(z.real for z in ph["eigenvalues"]) == pytest.approx([-0.3, -0.05])
    assert abs(cls["height"]["eigenvalues"][0]) < 1e-12
    # Without naming the height state, the two smallest real roots are taken.
    plain = classify_longitudinal_modes(A, height_index=None)
    assert sorted(z.real for z in plain["phugoid"]["eigenvalues"]) == pytest.approx([-0.05, 0.0])


def test_an_overdamped_short_period_is_not_taken_for_a_phugoid() -> None:
    # F4N at its default approach: short period two real roots, phugoid oscillatory
    from aftc_jsb.plant.linearize import jacobian
    from aftc_jsb.plant.trim import trim

    A = jacobian(trim("F4N")).a
    cls = classify_longitudinal_modes(A)
    sp, ph = cls["short_period"], cls["phugoid"]
    assert sp["kind"] == "short_period (real)" and ph["kind"] == "oscillatory"
    assert min(abs(z) for z in sp["eigenvalues"]) > ph["wn_rad_s"]
    assert abs(cls["height"]["eigenvalues"][0]) < 0.01 and cls["other"] == []


def test_compare_eigenvalues_matches_by_assignment() -> None:
    ref = np.diag([-1.0, -2.0, -3.0, 0.0])
    perm = np.diag([-3.03, 0.001, -1.01, -2.02])
    out = compare_eigenvalues(ref, perm)
    matched = {p["ref"].real: p["id"].real for p in out["pairs"]}
    assert matched == {-1.0: -1.01, -2.0: -2.02, -3.0: -3.03, 0.0: 0.001}
    rel = {p["ref"].real: p["rel_error"] for p in out["pairs"]}
    assert rel[-3.0] == pytest.approx(0.01) and rel[0.0] == pytest.approx(0.001 / 3e-3)
    assert out["max_abs_error"] == pytest.approx(0.03)
    A, _ = _approach()
    T = np.random.default_rng(1).standard_normal((5, 5)) + 3 * np.eye(5)
    same = compare_eigenvalues(A, T @ A @ np.linalg.inv(T))
    assert same["max_rel_error"] < 1e-10
    with pytest.raises(AftcError, match="A_id"):
        compare_eigenvalues(A, A[:4, :4])
