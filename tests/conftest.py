"""Shared fixtures: trim points are computed once per session (real JSBSim, no mocks)."""

from __future__ import annotations

import pytest

from aftc_jsb.plant.trim import TrimPoint, trim


@pytest.fixture(scope="session")
def cvf_trim() -> TrimPoint:
    """Our aircraft on the default approach: 140 kt CAS, -3.5 deg, 1000 ft."""
    return trim("cvf", 140.0, -3.5, 1000.0)
