"""Bounds on scenario expressions: every G(x), w(t) and gamma(t) parses in
well under 100 ms into an expression or one line of refusal, and ``check`` and ``run`` agree.

Before the bounds, ``9**9**9`` and ``1e308*10`` were accepted (inf at every frame), 5,000
unary minus signs were refused or not depending on the caller's stack depth, and a
100,000-term sum reached Python's parser.
"""

from __future__ import annotations

import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aftc_jsb.errors import AftcError
from aftc_jsb.learning.bundle import ModelBundle
from aftc_jsb.scenario.expression import (
    MAX_CHARS,
    MAX_NESTING,
    MAX_NODES,
    MAX_TOKENS,
    STACK_DEPTH,
    STATE_VARIABLES,
    Expression,
)
from aftc_jsb.scenario.parse import load_scenario, parse_scenario, scenarios_dir

ROOT = scenarios_dir().parent.parent
BUDGET_S = 0.1
BASE = tomllib.loads((scenarios_dir() / "nominal.toml").read_text())


def _parse(source: object, variables: tuple[str, ...]) -> tuple[str | None, float]:
    start = time.perf_counter()
    try:
        Expression.parse(source, variables, "G[0]")
        result = None
    except AftcError as err:
        result = str(err)
    return result, time.perf_counter() - start


def outcome(source: object, variables: tuple[str, ...] = STATE_VARIABLES) -> str | None:
    """None if ``source`` parses, else the refusal; either within the budget (the best of up
    to three tries: the machine is shared, and the bound is on the work, not the scheduler)."""
    Expression.parse("1 + 2 * 3", STATE_VARIABLES, "G[0]")(*[0.0] * 6)  # numba loaded once
    result, elapsed = _parse(source, variables)
    for _ in range(2):
        if elapsed < BUDGET_S:
            break
        again, t = _parse(source, variables)
        assert again == result
        elapsed = min(elapsed, t)
    assert elapsed < BUDGET_S, f"{str(source)[:60]!r}: {elapsed * 1e3:.1f} ms"
    if result is not None:
        assert result.startswith("G[0]") and "\n" not in result and len(result) < 300, result
    return result


ADVERSARIAL = {
    "9**9**9": "constant part '9**9**9' is inf",
    "9**" * 30 + "9": "constant part '9**9**9' is inf",
    "x1**" * 30 + "x1": None,  # a tower of variables: 31 pending values, allowed
    "1e308*10": "constant part '1e308*10' is inf",
    "1e308 + 1e308 + x1": "constant part '1e308 + 1e308' is inf",
    "min(1e308*10, x1)": "constant part '1e308*10' is inf",
    "10**400": "is inf",
    "2**1024 * x1": "constant part '2**1024' is inf",
    "exp(1000)": "is inf",
    "1/0 + x1": "constant part '1/0' is inf",
    "sqrt(-1) * x1": "constant part 'sqrt(-1)' is nan",
    "x1 / 0": None,  # not constant: inf or NaN by the documented IEEE semantics
    "1e-320 * x1 + 1e300": None,
    "1" + "0" * 400: "out of the float range",
    "-" * 5000 + "x1": "has 5,001 tokens (at most 1,500)",
    "-" * MAX_NESTING + "x1": f"nests deeper than {MAX_NESTING} levels",
    "-" * (MAX_NESTING - 1) + "x1": None,
    "sin(" * 150 + "x1" + ")" * 150: None,
    "+".join(["x1"] * 100_000): "characters long (at most 10,000)",
    "+".join(["x1"] * 500): None,  # a flat sum: 999 nodes, nesting 2
    "+".join(["x1"] * 501): f"more than {MAX_NODES:,} operands",
    "(x1 + " * (STACK_DEPTH - 1) + "x1" + ")" * (STACK_DEPTH - 1): None,
    "(x1 + " * STACK_DEPTH + "x1" + ")" * STACK_DEPTH: f"deeper than {STACK_DEPTH} pending",
    "x1" + " " * (MAX_CHARS - 2): None,
    "x1" + " " * (MAX_CHARS - 1): "characters long",
}


@pytest.mark.parametrize(
    ("source", "needle"), list(ADVERSARIAL.items()), ids=range(len(ADVERSARIAL))
)
def test_adversarial_expressions_are_bounded(source: str, needle: str | None) -> None:
    got = outcome(source)
    assert (got is None) if needle is None else (got is not None and needle in got), got


_leaf = st.one_of(
    st.sampled_from([*STATE_VARIABLES, "pi", "e", "0", "1", "2.5", "1e308", "1e-320", "9"]),
    st.floats(allow_nan=False, allow_infinity=False).map(lambda v: f"({v!r})"),
)


def _node(children: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
    binary = st.tuples(children, st.sampled_from(["+", "-", "*", "/", "**"]), children)
    return st.one_of(
        binary.map(lambda t: f"({t[0]} {t[1]} {t[2]})"),
        binary.map(lambda t: f"{t[0]}{t[1]}{t[2]}"),  # unparenthesised: precedence decides
        st.tuples(st.sampled_from(["-", "+"]), children).map("".join),
        st.tuples(st.sampled_from(["sin", "exp", "sqrt", "abs", "tanh"]), children).map(
            lambda t: f"{t[0]}({t[1]})"
        ),
        st.lists(children, min_size=2, max_size=4).map(lambda xs: f"max({', '.join(xs)})"),
    )


random_expressions = st.recursive(_leaf, _node, max_leaves=40)
adversarial_forms = st.one_of(
    st.tuples(st.sampled_from(["9", "x1", "2", "1e10", "0.5"]), st.integers(1, 80)).map(
        lambda t: "**".join([t[0]] * t[1])
    ),
    st.tuples(st.sampled_from(["-", "+", "- ", "-(", "sin("]), st.integers(0, 6000)).map(
        lambda t: t[0] * t[1] + "x1" + ")" * (t[1] if "(" in t[0] else 0)
    ),
    st.integers(0, 80).map(lambda n: "(x1 + " * n + "x1" + ")" * n),
    st.integers(0, 400).map(lambda n: "1" + "0" * n + " * x1"),
    st.integers(1, 400).map(lambda n: f"10**{n} * x1"),
    st.tuples(st.sampled_from(["+", "*", "-", "/"]), st.integers(1, 100_000)).map(
        lambda t: t[0].join(["x1"] * t[1])
    ),
    st.floats(allow_nan=False).map(lambda v: f"{v!r} * {v!r} + x1"),
)


@pytest.mark.slow
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(random_expressions, adversarial_forms))
def test_any_expression_parses_or_is_refused_within_100_ms(source: str) -> None:
    got = outcome(source)
    if got is None:  # a parsed expression evaluates, and w(t)/gamma(t) get the same bounds
        assert isinstance(Expression.parse(source, STATE_VARIABLES, "G[0]")(*[0.5] * 6), float)
    only_t = source.replace("x1", "t").replace("x2", "t").replace("x3", "t")
    only_t = only_t.replace("x4", "t").replace("x5", "t")
    assert (outcome(only_t, ("t",)) is None) == (outcome(only_t) is None)


def _scenario(G0: str) -> dict:
    return {**BASE, "duration_s": 0.1, "disturbances": {"G": [G0, "0", "0"]}}


AGREEMENT = [
    "9**9**9",
    "1e308*10",
    "-" * 5000 + "x1",
    "+".join(["x1"] * 100_000),
    "(x1 + " * 31 + "x1" + ")" * 31,  # 32 pending values: the most the evaluator holds
    "(x1 + " * 32 + "x1" + ")" * 32,
    "(x1 + " * 33 + "x1" + ")" * 33,
    "x1**" * 30 + "x1",
    "-" * (MAX_NESTING - 1) + "x1",
    "+".join(["x1"] * 500),
    "sin(x2) - cos(x4) + 1e300 * x1",
    "x1 / 0",
]


@pytest.mark.parametrize("G0", AGREEMENT, ids=range(len(AGREEMENT)))
def test_check_and_run_agree(G0: str, tmp_path: Path) -> None:
    from aftc_jsb.runner import run

    path = tmp_path / "s.toml"
    path.write_text(_toml(_scenario(G0)), encoding="utf-8")
    try:
        parse_scenario(_scenario(G0))
        checked = None
    except AftcError as err:
        checked = str(err)
    try:
        result = run(
            load_scenario(path), plant="linear", bundle=ModelBundle.open(ROOT / "data/cvf")
        )
        ran = None
        assert 1 <= result.info["frames"] <= 12  # flown (a huge G may stop it early)
    except AftcError as err:
        ran = str(err).removeprefix(f"{path}: ")
    assert checked == ran


@pytest.mark.slow
def test_refusals_through_the_cli_are_one_line_exit_2(tmp_path: Path) -> None:
    for i, G0 in enumerate(("9**9**9", "-" * 5000 + "x1", "+".join(["x1"] * 100_000))):
        path = tmp_path / f"s{i}.toml"
        path.write_text(_toml(_scenario(G0)), encoding="utf-8")
        for command in (["check", str(path)], ["run", str(path), "--plant", "linear"]):
            if command[0] == "run":
                command += ["--out", str(tmp_path / f"out{i}")]
            res = subprocess.run(
                [sys.executable, "-m", "aftc_jsb.cli", *command],
                capture_output=True,
                text=True,
                timeout=60,
            )
            assert res.returncode == 2, res.stderr
            assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr
            assert "disturbances.G[0]" in res.stderr
            assert not (tmp_path / f"out{i}" / "summary.json").exists()


def test_gamma_and_w_get_the_same_bounds() -> None:
    law = {**BASE["law"], "gamma": "0.02 + 0 * 9**9**9"}
    with pytest.raises(AftcError, match=r"law\.gamma: .* is inf"):
        parse_scenario({**BASE, "law": law})
    law = {**BASE["law"], "gamma": "-" * 5000 + "t"}
    with pytest.raises(AftcError, match=r"law\.gamma: .* tokens"):
        parse_scenario({**BASE, "law": law})
    dist = {"F": [[1.0], [0.0], [0.0]], "w": ["1e308*10 + t"]}
    with pytest.raises(AftcError, match=r"disturbances\.w\[0\]: .* is inf"):
        parse_scenario({**BASE, "disturbances": dist})
    dist = {"F": [[1.0], [0.0], [0.0]], "w": ["+".join(["t"] * 100_000)]}
    with pytest.raises(AftcError, match=r"disturbances\.w\[0\]: .* characters long"):
        parse_scenario({**BASE, "disturbances": dist})
    law = {**BASE["law"], "gamma": float("inf")}
    with pytest.raises(AftcError, match=r"law\.gamma must be finite"):
        parse_scenario({**BASE, "law": law})


def _deep(frames: int, source: str) -> str | None:
    return outcome(source) if frames == 0 else _deep(frames - 1, source)


def test_the_verdict_does_not_depend_on_the_callers_stack_depth() -> None:
    # Python 3.11 builds the AST within (recursion limit - caller's depth) * 3 levels: at
    # most MAX_TOKENS levels reach it, so even 400 frames deep the same refusal comes back
    for source in ("-" * (MAX_TOKENS - 1) + "x1", "+".join(["x1"] * (MAX_TOKENS // 2))):
        assert _deep(0, source) == _deep(400, source) is not None


def _toml(raw: dict) -> str:
    """A flat TOML rendering of the scenario dicts used here (strings, numbers, tables)."""
    lines: list[str] = []
    tables: list[tuple[str, dict]] = []
    for key, value in raw.items():
        if isinstance(value, dict):
            tables.append((key, value))
        else:
            lines.append(f"{key} = {_value(value)}")
    for name, table in tables:
        lines.append(f"[{name}]")
        lines += [f"{k} = {_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return repr(v)
