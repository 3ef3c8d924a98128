"""Scenario files: shipped ones load, malformed ones get only clean, key-naming errors."""

from __future__ import annotations

import subprocess
import sys
import tomllib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aftc_jsb.errors import AftcError
from aftc_jsb.scenario.parse import load_scenario, parse_scenario, scenarios_dir, shipped_scenarios

REQUIRED = {
    "paper-fig",
    "paper-prose",
    "nominal",
    "fault-loss",
    "fault-outage",
    "fault-stuck",
    "fault-hardover",
    "fault-float",
    "fault-rate-limit",
    "fault-position-limit",
}


def test_every_shipped_scenario_loads() -> None:
    assert set(shipped_scenarios()) >= REQUIRED
    for name in shipped_scenarios():
        assert load_scenario(name).name == name


def test_paper_fig_is_section_4_literally() -> None:
    s = load_scenario("paper-fig")
    rho = {f.actuator: f.rho_sigma for f in s.faults.faults}
    assert rho == {"de": (0.5, 0.0), "dc": (0.0, 0.0)}  # dp untouched: rho_3 = 1
    assert s.x0 == (0.7, -1.0, 0.8, 1.2, 1.3)
    assert s.law.R_switches[0][0] == 15.0 and s.law.R_switches[0][1][0][0] == 0.01
    assert (s.law.eps, s.law.k4_hat0, s.law.k5_hat0, s.law.r4, s.law.r5) == (1, 1.45, 0.9, 20, 20)
    assert s.disturbance.G[1].source == "0" and "sin(x2)" in s.disturbance.G[0].source


def test_paper_prose_sticks_the_third_actuator() -> None:
    s = load_scenario("paper-prose")
    dp = [f for f in s.faults.faults if f.actuator == "dp"][0]
    assert dp.rho_sigma == (0.0, 1.0) and dp.stuck.kind == "sine"


BASE = tomllib.loads((scenarios_dir() / "paper-fig.toml").read_text())


@pytest.mark.parametrize(
    ("patch", "needle"),
    [
        ({"bogus": 1}, "unknown key(s) bogus"),
        ({"law": {**BASE["law"], "eps": "one"}}, "law.eps: expected a number"),
        (
            {"faults": [{"actuator": "de", "kind": "loss", "rho": 1.5, "onset_s": 15}]},
            "faults[0].rho: must be in [0, 1]",
        ),
        (
            {
                "faults": [
                    {
                        "actuator": "de",
                        "kind": "stuck",
                        "sigma": 1,
                        "rho": 0.5,
                        "onset_s": 1,
                        "stuck": {"value": 1},
                    }
                ]
            },
            "sigma = 1 needs rho = 0",
        ),
        ({"faults": [{"actuator": "de", "kind": "outage", "onset_s": 99}]}, "onset_s: 99 s is not"),
        (
            {"disturbances": {"G": ["__import__('os').system('true')", "0", "0"]}},
            "disturbances.G[0]",
        ),
        ({"disturbances": {"G": ["x1", "0"]}}, "G needs 3 components"),
        ({"initial": {"x0": [1, 2]}}, "initial.x0: expected a list of 5 numbers"),
        ({"law": {**BASE["law"], "R": -1.0}}, "law.R: must be symmetric positive definite"),
        (
            {"faults": [{"actuator": "dz", "kind": "loss", "rho": 0.5, "onset_s": 1}]},
            "faults[0].actuator: must be one of",
        ),
    ],
)
def test_bad_scenarios_name_the_key(patch: dict, needle: str) -> None:
    with pytest.raises(AftcError) as err:
        parse_scenario({**BASE, **patch})
    assert needle in str(err.value)


_scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-5, 5), st.floats(allow_nan=True), st.text(max_size=8)
)
_values = st.recursive(
    _scalars,
    lambda c: (
        st.lists(c, max_size=4)
        | st.dictionaries(
            st.sampled_from(
                ["rho", "kind", "onset_s", "x0", "G", "R", "Q", "eps", "name", "stuck"]
            ),
            c,
            max_size=4,
        )
    ),
    max_leaves=12,
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    section=st.sampled_from(
        [
            "law",
            "faults",
            "initial",
            "disturbances",
            "aircraft",
            "duration_s",
            "seed",
            "fault_reference",
        ]
    ),
    value=_values,
)
def test_malformed_scenarios_give_only_clean_errors(section: str, value: object) -> None:
    raw = {**BASE, section: value}
    try:
        parse_scenario({k: v for k, v in raw.items() if v is not None})
    except AftcError as exc:
        assert str(exc) and "\n" not in str(exc)


def test_check_cli_exit_codes(tmp_path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[law]\neps = -1\n")
    res = subprocess.run(
        [sys.executable, "-m", "aftc_jsb.cli", "check", str(bad)], capture_output=True, text=True
    )
    assert res.returncode == 2 and "law.eps" in res.stderr and "Traceback" not in res.stderr
    ok = subprocess.run(
        [sys.executable, "-m", "aftc_jsb.cli", "check", "paper-fig"], capture_output=True, text=True
    )
    assert ok.returncode == 0 and '"paper-fig"' in ok.stdout
