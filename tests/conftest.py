"""Shared fixtures: trim points are computed once per session (real JSBSim, no mocks);
the shipped data is located through the package, so the suite runs from any folder."""

from __future__ import annotations

from pathlib import Path

import pytest

from aftc_jsb.plant.trim import TrimPoint, trim
from aftc_jsb.resources import bundle_dir


@pytest.fixture(scope="session")
def cvf_trim() -> TrimPoint:
    """Our aircraft on the default approach: 140 kt CAS, -3.5 deg, 1000 ft."""
    return trim("cvf", 140.0, -3.5, 1000.0)


@pytest.fixture(scope="session")
def shipped_bundle() -> Path:
    """The shipped model bundle ``cvf`` (read only), found wherever the package is."""
    return bundle_dir()
