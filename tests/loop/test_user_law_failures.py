"""Your own law fails like a scenario does: a law that cannot be loaded or made is one line and
exit 2 before any flight; one that fails mid-run stops its plant with a named termination, the
log and summary written, exit 1; a wall-clock limit ends a run (and a law that hangs)."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from patched_scenarios import patched_scenario

from aftc_jsb.analysis.run_files import run_and_save
from aftc_jsb.cli import main
from aftc_jsb.errors import AftcError
from aftc_jsb.loop.law import LqrLaw, NoControl
from aftc_jsb.loop.runner import run
from aftc_jsb.loop.wall_clock import WallClock
from aftc_jsb.scenario.parse import parse_scenario, scenarios_dir

DT = 1.0 / 120.0  # the shipped bundle's frame
FLOWN = ("log.parquet", "summary.json")

LAWS = '''
import sys, time
import numpy as np
from aftc_jsb.loop.law import LqrLaw, NoControl


class After(LqrLaw):
    """LQR until t_fail, then does what ``how`` says."""

    def __init__(self, K_t, how, t_fail=0.25):
        super().__init__(K_t)
        self.how, self.t_fail = how, t_fail

    def compute(self, t, x, out):
        super().compute(t, x, out)
        if t < self.t_fail - 1e-9:
            return out
        if self.how == "zero":
            return 1 / 0
        if self.how == "exit":
            sys.exit(3)
        if self.how == "short":
            return np.zeros(2)
        if self.how == "nan":
            out[1] = np.nan
            return out
        if self.how == "sleep":
            time.sleep(100)
        while self.how == "spin":
            pass
        return out


def zero(scenario, gains, m):
    return After(gains.K_t, "zero")


def exits(scenario, gains, m):
    return After(gains.K_t, "exit")


def short(scenario, gains, m):
    return After(gains.K_t, "short", 0.0)


def nan(scenario, gains, m):
    return After(gains.K_t, "nan")


def spin(scenario, gains, m):
    return After(gains.K_t, "spin")


def raises(scenario, gains, m):
    raise RuntimeError("no gains for me")


def returns_none(scenario, gains, m):
    LqrLaw(gains.K_t)


class Duck:
    def compute(self, t, x, out):
        return out


def duck(scenario, gains, m):
    return Duck()


def two_args(scenario, gains):
    return LqrLaw(gains.K_t)


def two_inputs(scenario, gains, m):
    return NoControl(2)
'''


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    """The CLI in a fresh interpreter (as tests/test_cli.py runs it)."""
    return subprocess.run(
        [sys.executable, "-m", "aftc_jsb.cli", *args], capture_output=True, text=True, timeout=120
    )


def short_scenario(tmp_path: Path, bundle: Path, duration_s: float = 1.0) -> Path:
    """``nominal`` for ``duration_s`` with the shipped bundle, as a TOML file in tmp_path."""
    text = (scenarios_dir() / "nominal.toml").read_text()
    text = text.replace("duration_s = 60.0", f"duration_s = {duration_s}")
    text = text.replace('models = "data/cvf"', f'models = "{bundle}"')
    path = tmp_path / "short.toml"
    path.write_text(text)
    return path


@pytest.fixture
def short(tmp_path: Path, shipped_bundle: Path) -> Path:
    return short_scenario(tmp_path, shipped_bundle)


@pytest.fixture
def laws(tmp_path: Path) -> Path:
    path = tmp_path / "laws.py"
    path.write_text(LAWS)
    return path


def cli(capfd: pytest.CaptureFixture[str], *args: str) -> tuple[int, list[str]]:
    """The CLI in this process: its exit status and its stderr lines."""
    capfd.readouterr()
    rc = main([*args, "-q"])
    return rc, capfd.readouterr().err.strip().splitlines()


def files(out: Path) -> set[str]:
    return {p.name for p in out.iterdir()} if out.is_dir() else set()


def terminations(out: Path) -> dict[str, str]:
    summary = json.loads((out / "summary.json").read_text())
    return {p: s["termination"] for p, s in summary["plants"].items()}


# --- 1. loading and making the law: one line, exit 2, nothing flown ---------------------------

BAD_FILES = {
    "syntax-error": ("def f(:\n", "does not compile: "),
    "raises-at-import": ("raise RuntimeError('at import')\n", "raised RuntimeError: at import"),
}

BAD_FACTORIES = {
    "raises": "the factory raised RuntimeError: no gains for me",
    "returns_none": "the factory returned None, not a ControlLaw",
    "duck": "the factory returned a Duck, not an aftc_jsb.law.ControlLaw",
    "two_args": "the factory must take (scenario, gains, m), its signature is (scenario, gains)",
    "two_inputs": "its NoControl has m = 2 inputs, the aircraft has 3",
}


def assert_refused(rc: int, err: list[str], needles: tuple[str, ...], out: Path) -> None:
    assert rc == 2, err
    assert len(err) == 1 and "Traceback" not in err[0], err
    for needle in needles:
        assert needle in err[0], err
    assert not files(out) & set(FLOWN)


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_a_law_file_that_fails_to_load_is_one_line_exit_2(
    tmp_path: Path, short: Path, capfd: pytest.CaptureFixture[str], case: str
) -> None:
    text, cause = BAD_FILES[case]
    bad = tmp_path / "bad.py"
    bad.write_text(text)
    out = tmp_path / "o"
    rc, err = cli(capfd, "run", str(short), "--law", f"{bad}:law", "--out", str(out))
    assert_refused(rc, err, (f"{bad}:law", cause), out)


@pytest.mark.slow
def test_a_law_file_calling_sys_exit_at_import_is_one_line_exit_2(
    tmp_path: Path, short: Path
) -> None:
    bad = tmp_path / "quits.py"
    bad.write_text("import sys\nsys.exit(3)\n")
    out = tmp_path / "o"
    res = run_cli("run", str(short), "--law", f"{bad}:law", "--out", str(out), "-q")
    err = res.stderr.strip().splitlines()
    assert_refused(res.returncode, err, (f"{bad}:law", "called sys.exit(3)"), out)


@pytest.mark.parametrize("factory", sorted(BAD_FACTORIES))
def test_a_factory_that_makes_no_law_is_one_line_exit_2(
    tmp_path: Path, short: Path, laws: Path, capfd: pytest.CaptureFixture[str], factory: str
) -> None:
    out = tmp_path / "o"
    rc, err = cli(capfd, "run", str(short), "--law", f"{laws}:{factory}", "--out", str(out))
    assert_refused(rc, err, (f"law {laws}:{factory}: ", BAD_FACTORIES[factory]), out)


def _raises(scenario: object, gains: object, m: int) -> NoControl:
    raise KeyError("K_t")


def _none(scenario: object, gains: object, m: int) -> None:
    return None


def _two(scenario: object, gains: object) -> NoControl:
    return NoControl(3)


@pytest.mark.parametrize(
    ("factory", "needle"),
    [
        (_raises, "_raises: the factory raised KeyError: 'K_t'"),
        (_none, "_none: the factory returned None"),
        (_two, "_two: the factory must take (scenario, gains, m)"),
        (lambda scenario, gains, m: object(), "the factory returned a object, not an"),
    ],
)
def test_python_callers_get_an_aftc_error_before_any_flight(
    factory: Callable[..., object], needle: str
) -> None:
    sc = patched_scenario("nominal", duration_s=1.0)
    with pytest.raises(AftcError) as caught:
        run(sc, plant="linear", law=factory)
    assert needle in str(caught.value) and "\n" not in str(caught.value)
    assert "test_user_law_failures.py:" in str(caught.value)  # the factory's file named


# --- 2. failing mid-run: a named termination, log and summary written, exit 1 -----------------


@pytest.mark.parametrize(
    ("factory", "termination"),
    [
        ("zero", "law raised ZeroDivisionError at t = 0.250 s: division by zero"),
        pytest.param("exits", "law raised SystemExit at t = 0.250 s: 3", marks=pytest.mark.slow),
        pytest.param(
            "short", "law returned 2 values at t = 0.000 s, expected 3", marks=pytest.mark.slow
        ),
        pytest.param("nan", "law returned non-finite u at t = 0.250 s", marks=pytest.mark.slow),
    ],
)
def test_a_law_failing_mid_run_ends_its_plant_by_name_exit_1(
    tmp_path: Path, short: Path, laws: Path, capfd: pytest.CaptureFixture[str], factory: str,
    termination: str,
) -> None:  # fmt: skip
    out = tmp_path / "o"
    rc, err = cli(capfd, "run", str(short), "--law", f"{laws}:{factory}", "--out", str(out))
    assert rc == 1, err
    assert len(err) == 1 and "Traceback" not in err[0], err
    assert err[0] == (
        f"aftc-jsb: run ended early: 6dof: {termination}; linear: {termination} "
        f"(outputs written to {out})"
    )
    assert set(FLOWN) <= files(out)
    assert terminations(out) == {"6dof": termination, "linear": termination}


class _Interrupting(LqrLaw):
    def compute(self, t: float, x: np.ndarray, out: np.ndarray) -> np.ndarray:
        if t >= 0.25 - 1e-9:
            raise KeyboardInterrupt
        return super().compute(t, x, out)


@pytest.mark.slow
def test_keyboard_interrupt_in_the_law_still_means_interrupted(tmp_path: Path) -> None:
    sc = patched_scenario("nominal", duration_s=1.0)
    out = tmp_path / "o"
    with pytest.raises(KeyboardInterrupt):
        run_and_save(sc, out, plant="both", law=lambda s, g, m: _Interrupting(g.K_t))
    assert set(FLOWN) <= files(out)
    assert set(terminations(out).values()) == {"interrupted at t = 0.250 s"}


# --- 3. the wall-clock limit -------------------------------------------------------------------


@pytest.mark.slow
def test_a_law_that_hangs_is_ended_by_timeout_s_exit_1(
    tmp_path: Path, short: Path, laws: Path
) -> None:
    out = tmp_path / "o"
    t0 = time.perf_counter()
    res = run_cli("run", str(short), "--law", f"{laws}:spin", "--timeout-s", "1", "--out",
                  str(out), "-q")  # fmt: skip
    assert time.perf_counter() - t0 < 60.0
    err = res.stderr.strip().splitlines()
    assert res.returncode == 1, res.stderr
    assert len(err) == 1 and "Traceback" not in res.stderr, err
    assert "wall-clock limit 1 s reached at t = 0.250 s" in err[0]
    assert set(FLOWN) <= files(out)
    assert set(terminations(out).values()) == {"wall-clock limit 1 s reached at t = 0.250 s"}


class _Sleeping(LqrLaw):
    def compute(self, t: float, x: np.ndarray, out: np.ndarray) -> np.ndarray:
        if t >= 0.5 - 1e-9:
            time.sleep(100)
        return super().compute(t, x, out)


@pytest.mark.slow
def test_the_scenario_key_ends_a_sleeping_law(tmp_path: Path) -> None:
    sc = patched_scenario("nominal", duration_s=2.0, timeout_s=0.5)
    t0 = time.perf_counter()
    result, paths = run_and_save(sc, tmp_path / "o", law=lambda s, g, m: _Sleeping(g.K_t))
    assert time.perf_counter() - t0 < 30.0
    assert {paths[k].name for k in ("log", "summary")} == set(FLOWN)
    for term in result.terminations.values():
        assert term.startswith("wall-clock limit 0.5 s reached at t = "), term
        assert float(term.split("t = ")[1].removesuffix(" s")) <= 0.5


def test_the_limit_stops_the_compiled_loop_at_a_frame_boundary() -> None:
    sc = patched_scenario("nominal", duration_s=60.0).with_timeout(0.01)
    result = run(sc, plant="both")
    terms = set(result.terminations.values())
    assert len(terms) == 1 and terms.pop().startswith("wall-clock limit 0.01 s reached at t = ")
    assert result.info["frames"] < 60 * 120
    assert len(result.log) == result.info["frames"]


@pytest.mark.parametrize("value", [0, -1.0, "5", math.inf, math.nan, True])
def test_timeout_s_must_be_positive_and_finite(value: object) -> None:
    raw = {"duration_s": 1.0, "timeout_s": value}
    with pytest.raises(AftcError, match=r"scenario\.timeout_s|timeout_s"):
        parse_scenario(raw)
    sc = parse_scenario({"duration_s": 1.0, "timeout_s": 2})
    assert sc.timeout_s == 2.0 and sc.to_dict()["timeout_s"] == 2.0
    with pytest.raises(AftcError, match="--timeout-s"):
        sc.with_timeout(value)  # type: ignore[arg-type]


def test_timeout_s_on_the_command_line_is_checked_before_any_work(
    tmp_path: Path, short: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "o"
    rc, err = cli(capfd, "run", str(short), "--timeout-s", "0", "--out", str(out))
    assert rc == 2 and len(err) == 1 and "--timeout-s" in err[0], err
    assert not out.exists()


def _noop(signum: int, frame: object) -> None:
    """An outer SIGALRM handler (as the campaign's run_limited sets one)."""


@pytest.mark.parametrize("outer_s", [100.0, 1.0])
def test_an_outer_alarm_is_kept(outer_s: float) -> None:
    """A longer outer alarm is restored (handler and the time left); a shorter one is left
    armed and its handler in place (the limit is then checked at frame boundaries only)."""
    previous = signal.signal(signal.SIGALRM, _noop)
    try:
        signal.setitimer(signal.ITIMER_REAL, outer_s)
        with WallClock(50.0).running(alarm=True):
            inside = signal.getsignal(signal.SIGALRM)
        left, _ = signal.getitimer(signal.ITIMER_REAL)
        assert (inside is _noop) == (outer_s < 50.0)
        assert signal.getsignal(signal.SIGALRM) is _noop
        assert outer_s - 1.0 < left <= outer_s
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


# --- generated failures: every run ends written, with a named termination ----------------------


class _Failing(LqrLaw):
    """LQR until frame ``k``, then the failure ``how``."""

    def __init__(self, K_t: np.ndarray, how: str, k: int, size: int) -> None:
        super().__init__(K_t)
        self.how, self.t_fail, self.size = how, k * DT, size

    def compute(self, t: float, x: np.ndarray, out: np.ndarray) -> np.ndarray:
        super().compute(t, x, out)
        if t < self.t_fail - 1e-9 or self.how == "advance":
            return out
        if self.how == "raise":
            raise ValueError(f"bad\nframe at {t:.3f}")
        if self.how == "shape":
            return np.zeros(self.size)
        out[self.size % self.m] = math.nan if self.how == "nan" else -math.inf
        return out

    def advance(self, t: float, x: np.ndarray, dt: float) -> None:
        if self.how == "advance" and t >= self.t_fail - 1e-9:
            raise RuntimeError("advance failed")
        super().advance(t, x, dt)


def _expected(how: str, k: int, size: int) -> str:
    t = f"{k * DT:.3f}"
    if how == "raise":
        return f"law raised ValueError at t = {t} s: bad frame at {t}"
    if how == "advance":
        return f"law raised RuntimeError at t = {t} s: advance failed"
    if how == "shape":
        return f"law returned {size} value{'s' if size != 1 else ''} at t = {t} s, expected 3"
    return f"law returned non-finite u at t = {t} s"


@pytest.mark.slow
@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    how=st.sampled_from(["raise", "advance", "shape", "nan", "inf"]),
    k=st.integers(0, 119),
    size=st.sampled_from([1, 2, 4, 5]),
    plant=st.sampled_from(["both", "6dof", "linear"]),
)
def test_generated_law_failures_end_with_outputs_and_a_named_termination(
    tmp_path_factory: pytest.TempPathFactory, how: str, k: int, size: int, plant: str
) -> None:
    if how == "advance":
        k = min(k, 118)  # the 6-DOF's last frame is never advanced (the run ends there)
    sc = patched_scenario("nominal", duration_s=1.0)
    out = tmp_path_factory.mktemp("failing")
    result, paths = run_and_save(
        sc, out, plant=plant, law=lambda s, g, m: _Failing(g.K_t, how, k, size)
    )
    assert {paths["log"].name, paths["summary"].name} == set(FLOWN)
    assert set(FLOWN) <= files(out)
    want = _expected(how, k, size)
    assert result.terminations == {p: want for p in result.plants}
    assert terminations(out) == result.terminations
