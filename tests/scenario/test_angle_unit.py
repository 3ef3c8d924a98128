"""G(x)'s reading of the angles x2, x4 (degrees in x): as is, or converted to radians."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from aftc_jsb.errors import AftcError
from aftc_jsb.scenario.parse import load_scenario, parse_scenario, scenarios_dir


def _g(sc, x: list[float]) -> float:
    out = np.zeros(3)
    sc.disturbance.evaluate(0.0, np.array(x, dtype=float), out)
    return float(out[0])


def test_radians_reading_converts_x2_and_x4_only() -> None:
    deg, rad = load_scenario("paper-fig"), load_scenario("paper-fig-rad")
    x = [3.0, 90.0, 5.0, 180.0, 7.0]
    assert _g(deg, x) == pytest.approx(math.sin(90.0) - math.cos(180.0), abs=1e-15)
    assert _g(rad, x) == pytest.approx(math.sin(math.pi / 2) - math.cos(math.pi), abs=1e-15)
    assert rad.to_dict()["disturbances"]["G_angle_unit"] == "rad"
    assert deg.to_dict()["disturbances"]["G_angle_unit"] == "deg"


def test_an_unknown_angle_unit_is_refused() -> None:
    raw = tomllib.loads((scenarios_dir() / "paper-fig.toml").read_text())
    raw["disturbances"]["G_angle_unit"] = "grad"
    with pytest.raises(AftcError, match="G_angle_unit"):
        parse_scenario(raw)


def test_radians_without_g_is_refused() -> None:
    raw = tomllib.loads((scenarios_dir() / "paper-fig.toml").read_text())
    del raw["disturbances"]["G"]
    raw["disturbances"]["G_angle_unit"] = "rad"
    with pytest.raises(AftcError, match="G_angle_unit.*without G"):
        parse_scenario(raw)
