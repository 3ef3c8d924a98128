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
from aftc_jsb.scenario.disturbances import (
    RANDOM_SEED,
    SEED_MAX,
    Expression,
    MatchedDisturbance,
    Wind,
    glide_path_band,
    turbulence_sigma_fps,
)
from aftc_jsb.scenario.parse import parse_scenario, scenarios_dir

VARS = ("x1", "x2", "x3", "x4", "x5", "t")
BASE = tomllib.loads((scenarios_dir() / "lqr-baseline.toml").read_text())


def _flown(wind: dict, duration: float = 8.0) -> tuple[np.ndarray, str, dict]:
    raw = {**BASE, "duration_s": duration, "disturbances": {"wind": wind}}
    res = run(parse_scenario(raw), plant="6dof", bundle=ModelBundle.open(bundle_dir()))
    return res.log["6dof.x_dalpha"].to_numpy(), res.terminations["6dof"], res.info


def _alpha(wind: dict, duration: float = 8.0) -> tuple[np.ndarray, str]:
    alpha, term, _ = _flown(wind, duration)
    return alpha, term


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
    wind = {"turbulence_severity": 3}  # at 2500 ft the 20 ft wind speed cannot act (refused)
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


# --- turbulence seeds and settings that cannot act (item 4) -------------


def test_small_seeds_give_different_turbulence_and_jsbsim_gets_seed_plus_one() -> None:
    runs = {s: _flown({"turbulence_severity": 3, "seed": s}, duration=3.0) for s in (0, 1, 2)}
    logs = [alpha for alpha, _, _ in runs.values()]
    # before: JSBSim's minstd_rand0 seeds 0 and 1 (and -1, -2, 2**31 - 1) the same stream
    assert not np.array_equal(logs[0], logs[1]) and not np.array_equal(logs[1], logs[2])
    assert not np.array_equal(logs[0], logs[2])
    assert [info["turbulence_seed_jsbsim"] for _, _, info in runs.values()] == [1, 2, 3]
    assert _flown({}, duration=0.1)[2]["turbulence_seed_jsbsim"] is None
    top = Wind(turbulence_severity=1, seed=SEED_MAX)
    assert top.jsbsim_seed == 2**31 - 2 and top.jsbsim_settings()[RANDOM_SEED] == 2**31 - 2


@pytest.mark.parametrize("seed", [-1, -2, SEED_MAX + 1, 2**31 - 1, 2**32 + 1, 1e20, 1.0, True, "1"])
def test_seeds_jsbsim_cannot_hold_are_refused(seed: object) -> None:
    for where in ("wind", "top"):
        raw = {**BASE, "disturbances": {"wind": {"turbulence_severity": 3}}}
        if where == "wind":
            raw["disturbances"]["wind"]["seed"] = seed
        else:
            raw["seed"] = seed
        with pytest.raises(AftcError, match=r"seed must be .*\[0, 2147483645\]") as err:
            parse_scenario(raw)
        assert "\n" not in str(err.value)
    with pytest.raises(AftcError, match="seed"):
        Wind(seed=seed)  # type: ignore[arg-type]


def _wind_at(altitude_ft: float, duration: float, **wind: object) -> None:
    raw = {**BASE, "duration_s": duration, "disturbances": {"wind": wind}}
    raw["aircraft"] = {**BASE["aircraft"], "altitude_ft": altitude_ft}
    parse_scenario(raw)


def test_turbulence_settings_that_cannot_act_on_the_path_are_refused() -> None:
    with pytest.raises(AftcError, match=r"windspeed_20ft_kt: has no effect .*2000 ft"):
        _wind_at(2500.0, 8.0, turbulence_severity=3, turbulence_windspeed_20ft_kt=15.0)
    with pytest.raises(AftcError, match="turbulence_severity = 0"):
        _wind_at(1000.0, 8.0, turbulence_windspeed_20ft_kt=15.0)
    with pytest.raises(AftcError, match=r"turbulence_severity: 3 gives no turbulence"):
        _wind_at(800.0, 8.0, turbulence_severity=3)  # below 1000 ft: the 20 ft wind only
    with pytest.raises(AftcError, match=r"turbulence_severity: 1 gives no turbulence"):
        _wind_at(20000.0, 8.0, turbulence_severity=1)  # MIL-F-8785C Fig. 7: 0 above 7500 ft
    _wind_at(2500.0, 60.0, turbulence_severity=3, turbulence_windspeed_20ft_kt=15.0)  # < 2000
    _wind_at(1500.0, 8.0, turbulence_severity=3, turbulence_windspeed_20ft_kt=15.0)
    _wind_at(800.0, 8.0, turbulence_severity=3, turbulence_windspeed_20ft_kt=15.0)
    _wind_at(20000.0, 8.0, turbulence_severity=3)


def test_the_path_band_and_jsbsim_intensity_by_altitude() -> None:
    low, high = glide_path_band(2500.0, 140.0, -3.5, 45.0, 1.3)
    assert high == pytest.approx(2500.0 + 1.3 / 0.3048)
    # measured: the 6-DOF on fault-loss passes 2000 ft at 34.5 s (a first log difference
    # between 0 and 15 kt at 20 ft); the band's rate, 14.6-15 ft/s, brackets it
    assert 2504.3 - 15.0 * 45.0 < low < 2504.3 - 14.6 * 45.0
    sigma = turbulence_sigma_fps
    assert sigma(3, 25.0, 900.0) == pytest.approx(2.5) and sigma(3, 0.0, 2500.0) > 6.9
    assert sigma(1, 25.0, 1500.0) == pytest.approx(
        0.5 * 2.5 + 0.5 * np.interp(1500, [500, 1750], [3.2, 2.2])
    )
    assert sigma(0, 25.0, 500.0) == 0.0 and sigma(1, 0.0, 8000.0) == 0.0


def test_the_shipped_turbulence_campaign_varies_what_acts() -> None:
    from aftc_jsb.experiments.campaign import expand, load_spec

    spec = load_spec(scenarios_dir().parent / "campaigns" / "turbulence-seeds.toml")
    runs = expand(spec)
    winds = [r.scenario["disturbances"]["wind"] for r in runs]
    assert all("turbulence_windspeed_20ft_kt" not in w for w in winds)
    assert len({w["seed"] for w in winds}) == len(winds)
    assert len({w["turbulence_severity"] for w in winds}) > 1
    for r in runs:
        parse_scenario(r.scenario)
