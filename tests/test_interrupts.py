"""SIGINT and SIGTERM during a run: it stops at a frame boundary, writes its outputs (as one set)
with termination "interrupted by SIG...", and the CLI exits 130 / 143."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from aftc_jsb import interrupts
from aftc_jsb.analysis.run_files import RUN_FILES
from aftc_jsb.atomic import INCOMPLETE_MARKER, TEMP_MARK
from aftc_jsb.scenario.parse import scenarios_dir

# the files of a run without a ship (fig4_approach.png) or --acmi (flight.acmi)
WRITTEN = tuple(f for f in RUN_FILES if f not in ("fig4_approach.png", "flight.acmi"))

# The CLI, with a flag file written as the closed loop starts (so the signal lands in the loop,
# not in the imports), on paper-fig-slow lengthened to 600 s (the linear plant flies all of
# it: several seconds of frames).
WRAPPER = """
import pathlib, sys
import aftc_jsb.loop.closed_loop as closed_loop
original = closed_loop.ClosedLoop.run
def run(self):
    pathlib.Path(sys.argv[1]).write_text("flying")
    return original(self)
closed_loop.ClosedLoop.run = run
from aftc_jsb.cli import main
sys.exit(main(["run", sys.argv[2], "--out", sys.argv[3], "-q"]))
"""


@pytest.fixture(scope="module")
def long_scenario(tmp_path_factory: pytest.TempPathFactory) -> Path:
    text = (scenarios_dir() / "paper-fig-slow.toml").read_text()
    text = text.replace("duration_s = 60.0", "duration_s = 600.0")
    text = text.replace('models = "data/cvf"', f'models = "{Path("data/cvf").resolve()}"')
    path = tmp_path_factory.mktemp("sc") / "long.toml"
    path.write_text(text)
    return path


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_the_run_writes_it_and_exits_128_plus_signum(
    tmp_path: Path, long_scenario: Path, sig: int, code: int
) -> None:
    flag, out = tmp_path / "flag", tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-c", WRAPPER, str(flag), str(long_scenario), str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while not flag.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    time.sleep(0.1)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=60)
    name = signal.Signals(sig).name
    assert proc.returncode == code, stderr
    assert f"interrupted by {name}" in stderr and "Traceback" not in stderr
    assert {p.name for p in out.iterdir()} == set(WRITTEN)  # one complete set, no marker
    summary = json.loads((out / "summary.json").read_text())
    terminations = [s["termination"] for s in summary["plants"].values()]
    assert any(t.startswith(f"interrupted by {name} at t = ") for t in terminations), terminations
    assert summary["info"]["interrupted_by"] == name
    assert summary["info"]["frames"] < 600 * 120


@pytest.mark.slow
def test_an_interrupt_while_figures_are_written_keeps_one_complete_set(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The new flight is kept: its log and summary replace the previous set as one, the
    previous figures are retired (never the new log beside the old figures), and the summary
    names what the interrupt left unwritten."""
    from aftc_jsb.analysis import run_files
    from aftc_jsb.analysis.run_files import run_and_save
    from aftc_jsb.scenario.parse import load_scenario

    sc = dataclasses.replace(load_scenario("fault-loss"), duration_s=1.0)
    out = tmp_path / "run"
    run_and_save(sc, out, plant="linear")

    def interrupted(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(run_files, "figure_states", interrupted)
    sc2 = dataclasses.replace(sc, duration_s=2.0)
    with pytest.raises(KeyboardInterrupt):
        run_and_save(sc2, out, plant="linear")
    assert {p.name for p in out.iterdir()} == {"log.parquet", "summary.json",
                                               "fig1_estimates.png"}  # fmt: skip
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"]["duration_s"] == 2.0  # the new flight
    assert set(summary["outputs"]["failed"]) == {"fig2_states.png", "fig3_inputs.png"}
    assert not any(TEMP_MARK in p.name or p.name == INCOMPLETE_MARKER for p in out.iterdir())


def test_signals_as_interrupts_is_restorable_and_names_the_signal() -> None:
    previous = signal.getsignal(signal.SIGTERM)
    mark = interrupts.received_count()
    with pytest.raises(interrupts.Interrupted) as info, interrupts.signals_as_interrupts():
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)  # the handler raises before this ends
    assert signal.getsignal(signal.SIGTERM) is previous
    assert isinstance(info.value, KeyboardInterrupt)
    assert info.value.signal_name == "SIGTERM" and interrupts.exit_code(info.value) == 143
    assert interrupts.received_since(mark) == signal.SIGTERM
    assert interrupts.exit_code(KeyboardInterrupt()) == 130


def test_deferred_signals_deliver_after_the_block() -> None:
    steps = []
    with pytest.raises(interrupts.Interrupted), interrupts.signals_as_interrupts():
        with interrupts.deferred_signals():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
            steps.append("renames done")
        time.sleep(5)
    assert steps == ["renames done"]
