"""Scenario files: shipped ones load, malformed ones get only clean, key-naming errors."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import tomllib
from collections.abc import Callable

import pytest
from hypothesis import HealthCheck, assume, given, settings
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
        ({"law": {**BASE["law"], "eps": "one"}}, "law.eps must be a real number"),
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


# Validity of a random value for one section of BASE (paper-fig), decided here and not by
# the parser: (True, ()) valid; (False, needles) malformed, and the error must contain one of
# the needles (the section and the offending key); None: not decided here (skipped).
Verdict = tuple[bool, tuple[str, ...]] | None
_SIMPLE_EXPRESSION = re.compile(r"\s*([0-9]+(\.[0-9]*)?|x[1-5])\s*")


def _real(v: object, lo: float = -math.inf, strict: bool = False) -> bool:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        return False
    return v > lo if strict else v >= lo


def _malformed(*needles: str) -> Verdict:
    return False, needles


def _finish(
    section: str, value: object, checks: dict[str, Callable[[object], bool | None]]
) -> Verdict:
    """A table's verdict: every key known and passing its check. The needles name the
    table, and any unknown or failing key, so the parser may report them in any order."""
    if not isinstance(value, dict):
        return _malformed(f"scenario.{section}")
    where = f"scenario.{section}"
    unknown = sorted(set(value) - set(checks))
    results = {k: checks[k](v) for k, v in value.items() if k in checks}
    bad = [f"{where}.{k}" for k, ok in results.items() if ok is False]
    if unknown or bad:
        return _malformed(*bad, *(f"{where}: unknown key(s) {k}" for k in unknown))
    return None if None in results.values() else (True, ())


def _weight_ok(key: str, v: object) -> bool | None:
    """Q (>= 0; the parser allows -1e-12 of rounding) or R (> 0) as a scalar or a diagonal."""
    if key == "Q":
        return _real(v, -1e-12)
    if isinstance(v, list) and len(v) == 3 and all(isinstance(r, list) for r in v):
        return None  # 3x3 rows: symmetry and definiteness are left to the other tests
    if isinstance(v, list) and len(v) == 3:
        return all(_real(d, 0.0, strict=True) for d in v)
    return _real(v, 0.0, strict=True)


_LAW_CHECKS: dict[str, Callable[[object], bool | None]] = {
    "kind": lambda v: v in ("adaptive", "lqr", "none"),
    "eps": lambda v: _real(v, 0.0, strict=True),
    "Q": lambda v: _weight_ok("Q", v),
    "R": lambda v: _weight_ok("R", v),
}


def _aircraft_name_ok(name: object) -> bool | None:
    if name == "cvf":
        return True
    if isinstance(name, str) and any(a in name for a in ("cvf", "F4N", "A4")):
        return None  # a path to a profile, or an aircraft without the faulted inputs
    return False


def _G_ok(G: object) -> bool | None:
    if G is None or G == []:
        return True
    if not isinstance(G, list) or len(G) != 3 or not all(isinstance(g, str) for g in G):
        return False
    if all(_SIMPLE_EXPRESSION.fullmatch(g) for g in G):
        return True
    return None  # other expressions: test_disturbances.py


# |x_i| limits of plant.envelope.Envelope (dv, dalpha, dq, dtheta, dh): x(0) beyond is refused
_X0_LIMITS = (20.0, 6.0, math.inf, 15.0, 150.0)


def _x0_ok(x0: object) -> bool:
    if not (isinstance(x0, list) and len(x0) == 5 and all(_real(v) for v in x0)):
        return False
    return all(abs(v) <= lim for v, lim in zip(x0, _X0_LIMITS, strict=True))


_TABLES: dict[str, dict[str, Callable[[object], bool | None]]] = {
    "law": _LAW_CHECKS,
    "aircraft": {"name": _aircraft_name_ok},
    "disturbances": {"G": _G_ok},
    "initial": {"x0": _x0_ok},
}


def _verdict(section: str, value: object) -> Verdict:
    if value is None:
        return True, ()  # the section is left out: its defaults
    if section in _TABLES:
        return _finish(section, value, _TABLES[section])
    if section == "duration_s":
        if _real(value) and 15.0 < value <= 3600.0:
            return True, ()
        if _real(value, 0.0, strict=True) and value <= 15.0:  # before BASE's faults and switch
            return _malformed("duration_s", "R_switch", "onset_s")
        return _malformed("scenario.duration_s")
    if section == "seed":
        # an integer JSBSim can hold distinctly (it gets seed + 1): 0 .. 2**31 - 3
        ok = isinstance(value, int) and not isinstance(value, bool) and 0 <= value < 2**31 - 2
        return (True, ()) if ok else _malformed("scenario.seed")
    if section == "fault_reference":
        return (True, ()) if value in ("trim", "zero") else _malformed("scenario.fault_reference")
    assert section == "faults"  # no sampled key is "actuator", so only [] is valid
    return (True, ()) if value == [] else _malformed("scenario.faults")


@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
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
    value=_scalars | _values,  # scalars too, else the top-level scalar keys get few
)
def test_malformed_scenarios_give_only_clean_errors(section: str, value: object) -> None:
    verdict = _verdict(section, value)
    assume(verdict is not None)
    assert verdict is not None
    valid, needles = verdict
    raw = {k: v for k, v in {**BASE, section: value}.items() if v is not None}
    if valid:
        parse_scenario(raw)  # a valid value is accepted
        return
    with pytest.raises(AftcError) as err:
        parse_scenario(raw)
    msg = str(err.value)
    assert msg and "\n" not in msg
    assert any(n in msg for n in needles), f"{section} = {value!r}: {msg!r} names none of {needles}"


@pytest.mark.slow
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


# --- messages that name the real cause ----------------------------------


def _stuck_fault(**keys: object) -> dict:
    return {"actuator": "de", "kind": "stuck", "onset_s": 1.0, **keys}


@pytest.mark.parametrize(
    ("patch", "needle"),
    [
        (  # was a TypeError traceback (len() of a float)
            {"faults": [_stuck_fault(stuck={"kind": "table", "times": 1.0, "values": 1.0})]},
            "faults[0].stuck.times: expected a list of numbers, got 1.0",
        ),
        (
            {"faults": [_stuck_fault(stuck={"kind": "table", "times": [0, 1], "values": 2})]},
            "faults[0].stuck.values: expected a list of numbers, got 2",
        ),
        (
            {"faults": [_stuck_fault(stuck={"kind": "table", "times": [0, "a"], "values": []})]},
            "faults[0].stuck.times[1] must be a real number",
        ),
        ({"duration_s": 1e9}, "duration_s: must be in (0, 3600], got 1e+09"),  # was "> 0"
        ({"duration_s": -1.0}, "duration_s: must be in (0, 3600], got -1"),
        (  # was ignored without a word
            {"faults": [_stuck_fault(stuck={"kind": "constant", "value": 1, "rate": 2})]},
            "faults[0].stuck.rate: does not apply to a stuck value of kind 'constant'",
        ),
        (
            {
                "faults": [
                    {"actuator": "de", "kind": "loss", "rho": 0.5, "onset_s": 1, "rate_limit": 5.0}
                ]
            },
            "faults[0].rate_limit: does not apply to a fault of kind 'loss'",
        ),
        (  # was "scenario.faults[0]: stuck.kind must be one of ..."
            {"faults": [_stuck_fault(stuck={"kind": "spline"})]},
            "faults[0].stuck.kind: must be one of ('constant', 'ramp', 'sine', 'table')",
        ),
        (  # was "unknown name 'inf'"
            {"law": {**BASE["law"], "gamma": math.inf}},
            "law.gamma must be finite, got inf",
        ),
        (
            {"disturbances": {"wind": {"turbulence_severity": 9}}},
            "turbulence_severity must be in [0, 7] (MIL-F-8785C), got 9",
        ),
    ],
)
def test_messages_name_the_real_cause(patch: dict, needle: str) -> None:
    with pytest.raises(AftcError) as err:
        parse_scenario({**BASE, **patch})
    assert needle in str(err.value) and "\n" not in str(err.value)


@pytest.mark.slow
def test_a_bad_stuck_table_through_the_cli_is_one_line_exit_2(tmp_path) -> None:
    bad = tmp_path / "stuck.toml"
    bad.write_text(
        '[[faults]]\nactuator = "de"\nkind = "stuck"\nonset_s = 1.0\n'
        'stuck = { kind = "table", times = 1.0, values = 1.0 }\n'
    )
    res = subprocess.run(
        [sys.executable, "-m", "aftc_jsb.cli", "check", str(bad)], capture_output=True, text=True
    )
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and "stuck.times" in res.stderr
