"""Disturbances: safe expressions, and JSBSim wind (steady, 1-cosine gust, seeded Dryden)."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from aftc_jsb.errors import AftcError
from aftc_jsb.learning.bundle import ModelBundle
from aftc_jsb.loop.runner import run
from aftc_jsb.resources import bundle_dir
from aftc_jsb.scenario.disturbances import Expression, MatchedDisturbance, Wind
from aftc_jsb.scenario.parse import parse_scenario, scenarios_dir

VARS = ("x1", "x2", "x3", "x4", "x5", "t")
BASE = tomllib.loads((scenarios_dir() / "lqr-baseline.toml").read_text())


def _alpha(wind: dict, duration: float = 8.0) -> tuple[np.ndarray, str]:
    raw = {**BASE, "duration_s": duration, "disturbances": {"wind": wind}}
    res = run(parse_scenario(raw), plant="6dof", bundle=ModelBundle.open(bundle_dir()))
    return res.log["6dof.x_dalpha"].to_numpy(), res.terminations["6dof"]


def test_paper_G_is_evaluated_as_written() -> None:
    g = Expression.parse("sin(x2) - cos(x4)", VARS, "G[0]")
    assert g(0.0, -1.0, 0.0, 1.2, 0.0, 0.0) == pytest.approx(math.sin(-1.0) - math.cos(1.2))


@pytest.mark.parametrize(
    "bad",
    [
        "__import__('os')",
        "x1.real",
        "open('f')",
        "[1, 2]",
        "x9",
        "lambda: 1",
        "'a'",
        "1 if x1 else 2",
        "True",
        "x1; x2",
        "().__class__",
    ],
)
def test_anything_but_arithmetic_is_refused(bad: str) -> None:
    with pytest.raises(AftcError, match="G"):
        Expression.parse(bad, VARS, "G[0]")


def test_F_w_is_shape_checked_and_added() -> None:
    d = MatchedDisturbance.build(3, None, [[1.0], [0.0], [2.0]], ["0.5"])
    out = d.evaluate(0.0, np.zeros(5), np.zeros(3))
    assert np.allclose(out, [0.5, 0.0, 1.0])
    with pytest.raises(AftcError, match="F must be 3 x 1"):
        MatchedDisturbance.build(3, None, [[1.0, 2.0]], ["0.5"])


def test_bad_F_and_wind_values_name_the_key() -> None:
    with pytest.raises(AftcError, match=r"disturbances\.F\[1\] must be a real number"):
        MatchedDisturbance.build(2, None, [[1.0], ["x"]], ["0.5"])
    with pytest.raises(AftcError, match="F given without w"):
        MatchedDisturbance.build(2, None, [[1.0], [2.0]], None)
    with pytest.raises(AftcError, match=r"wind\.steady_kt must be >= 0"):
        Wind(steady_kt=-1.0)
    with pytest.raises(AftcError, match=r"wind\.gust_kt must be finite"):
        Wind(gust_kt=math.inf)
    with pytest.raises(AftcError, match=r"wind\.gust_duration_s must be > 0"):
        Wind(gust_duration_s=0.0)


def test_dryden_turbulence_is_seeded() -> None:
    wind = {"turbulence_severity": 3, "turbulence_windspeed_20ft_kt": 15}
    a1, term = _alpha({**wind, "seed": 1})
    a2, _ = _alpha({**wind, "seed": 1})
    a3, _ = _alpha({**wind, "seed": 2})
    calm, _ = _alpha({})
    assert term == "completed"
    assert np.array_equal(a1, a2)
    assert np.abs(a1 - a3).max() > 0.05 and np.abs(a1 - calm).max() > 0.05


def test_vertical_cosine_gust_starts_when_asked() -> None:
    gust, term = _alpha({"gust_kt": 4.0, "gust_start_s": 2.0, "gust_duration_s": 1.5})
    calm, _ = _alpha({})
    start = round(2.0 * 120)
    assert term == "completed"
    assert np.abs(gust[:start] - calm[:start]).max() < 1e-9
    assert np.abs(gust[start:] - calm[start:]).max() > 0.5  # a 4 kt vertical gust: ~1 deg
