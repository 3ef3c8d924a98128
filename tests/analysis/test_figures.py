"""Figures leave matplotlib as they found it: no backend change, no pyplot figures."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from aftc_jsb.analysis.figures import figure_estimates


def test_importing_the_runner_and_compare_keeps_the_users_backend() -> None:
    code = (
        "import matplotlib; matplotlib.use('svg'); "
        "import aftc_jsb.runner, aftc_jsb.experiments.compare, aftc_jsb.analysis.figures; "
        "assert matplotlib.get_backend() == 'svg', matplotlib.get_backend()"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def test_a_figure_is_written_without_pyplot_state(tmp_path: Path) -> None:
    import matplotlib.pyplot as plt

    t = np.linspace(0, 1, 11)
    log = pd.DataFrame({"t": t, "6dof.k4_hat": t, "6dof.k5_hat": t**2})
    before = plt.get_fignums()
    path = figure_estimates(log, ["6dof"], [0.5], "test", tmp_path / "fig.png")
    assert path.read_bytes().startswith(b"\x89PNG")
    assert plt.get_fignums() == before
    assert [p.name for p in tmp_path.iterdir()] == ["fig.png"]  # no temporary left


# --- figures that do not mislead ---------------------------------------

import json  # noqa: E402
import math  # noqa: E402
from typing import Any  # noqa: E402

import pytest  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.text import Text  # noqa: E402

from aftc_jsb.analysis import figures as fm  # noqa: E402
from aftc_jsb.analysis.figmarks import renderer  # noqa: E402
from aftc_jsb.plant.coords import STATE_NAMES  # noqa: E402

DT = 1.0 / 120.0
INPUTS = ("de", "dc", "dp")
UNITS = {"de": "deg", "dc": "deg", "dp": "%"}
LIMITS = [
    {"input": "de", "min_dev": -27.7, "max_dev": 18.3},
    {"input": "dc", "min_dev": -8.0, "max_dev": 12.0},
    {"input": "dp", "min_dev": -55.2, "max_dev": 44.8},
]
EVENTS = [(15.0, "fault de loss (rho = 0.5), dc outage; R -> 0.01 I (K_t re-learned)")]


def _log(seconds: float = 20.0, linear_stop: int | None = 5, six_stop: int | None = None) -> Any:
    """Both plants: the 6-DOF a slow decaying oscillation (|dq| < 5 deg/s, dc command up to
    82 deg), the linear reference diverging to -5,000 in ``linear_stop`` frames, then NaN."""
    t = np.arange(int(round(seconds / DT))) * DT
    cols: dict[str, Any] = {"t": t}
    wave = np.exp(-t / 5) * np.sin(2 * t)
    blow = np.where(
        np.arange(len(t)) < (linear_stop or 0), -(10.0 ** np.minimum(np.arange(len(t)), 6)), np.nan
    )
    for p in ("6dof", "linear"):
        for i, s in enumerate(STATE_NAMES):
            cols[f"{p}.x_{s}"] = (i + 1) * wave + (0.7 if s == "dv" else 0.0) - 0.25 * (t > 15)
        for s in INPUTS:
            cols[f"{p}.ucmd_{s}"] = 10 * wave + (82 * t / t[-1] if s == "dc" else 0.0)
            cols[f"{p}.u_{s}"] = np.clip(cols[f"{p}.ucmd_{s}"], -8.0, 12.0)
        cols[f"{p}.k4_hat"] = 1.45 + 0.01 * t
        cols[f"{p}.k5_hat"] = 0.9 + 0.01 * t
    if linear_stop is not None:
        for k in list(cols):
            if k.startswith("linear."):
                cols[k] = blow * (1 if "x_" in k else 1e3) if k != "linear.k4_hat" else blow
    if six_stop is not None:
        for k in list(cols):
            if k.startswith("6dof."):
                cols[k] = np.where(np.arange(len(t)) < six_stop, cols[k], np.nan)
    return pd.DataFrame(cols)


DIVERGED = {"6dof": "completed", "linear": "linear state diverged at t = 0.042 s"}
BOTH_STOP = {
    "6dof": "envelope: |dalpha| = 6.04 > 6 at t = 3.250 s",
    "linear": "linear state diverged at t = 0.042 s",
}


def _texts(fig: Figure) -> list[Text]:
    """Every text but tick labels (those drawn count in the figure's tight bbox): figure
    texts, axes titles, axis labels, annotations, legends."""
    out: list[Text] = [t for t in fig.findobj(Text) if t.get_visible() and t.get_text()]
    ticks = {
        id(t)
        for ax in fig.axes
        for axis in (ax.xaxis, ax.yaxis)
        for tick in axis.get_major_ticks() + axis.get_minor_ticks()
        for t in (tick.label1, tick.label2)
    }
    return [t for t in out if id(t) not in ticks]


def _assert_inside_canvas(fig: Figure) -> None:
    r = renderer(fig)
    fig.canvas.draw()
    box = fig.bbox
    for text in _texts(fig):
        e = text.get_window_extent(r)
        inside = e.x0 >= box.x0 - 1 and e.y0 >= box.y0 - 1 and e.x1 <= box.x1 + 1
        assert inside and e.y1 <= box.y1 + 1, (text.get_text(), e, box)
    tight = fig.get_tightbbox(r)
    assert tight.x0 >= -0.02 and tight.y0 >= -0.02, tight
    assert tight.x1 <= fig.get_figwidth() + 0.02 and tight.y1 <= fig.get_figheight() + 0.02


def _captured(monkeypatch: pytest.MonkeyPatch, module: Any) -> list[Figure]:
    """The Figure objects ``module`` saves (save_figure replaced by a recorder)."""
    figs: list[Figure] = []

    def keep(fig: Figure, path: Any, dpi: int = 110) -> Path:
        figs.append(fig)
        return Path(path)

    monkeypatch.setattr(module, "save_figure", keep)
    return figs


def _ax_texts(ax: Axes) -> str:
    return "\n".join(t.get_text() for t in ax.texts)


def test_the_axes_are_set_by_the_plant_that_stayed_in_the_envelope() -> None:
    log = _log()
    fig = fm.draw_states(log, ["6dof", "linear"], EVENTS, "t", stops=DIVERGED)
    for ax, name in zip(fig.axes[:5], STATE_NAMES, strict=True):
        lo, hi = ax.get_ylim()
        a, b = log[f"6dof.x_{name}"].min(), log[f"6dof.x_{name}"].max()
        assert a - (b - a) < lo <= a and b <= hi < b + (b - a), (name, lo, hi)  # not -1e5
        assert "off the axes: linear reference (min" in _ax_texts(ax), name


def test_when_both_stop_the_last_to_stop_sets_the_axes() -> None:
    log = _log(seconds=3.25, six_stop=390)
    fig = fm.draw_states(log, ["6dof", "linear"], EVENTS, "t", stops=BOTH_STOP)
    lo, hi = fig.axes[2].get_ylim()
    assert lo > -20 and hi < 20
    assert "-1e+04" in _ax_texts(fig.axes[2])  # the note says how far the linear trace went


@pytest.mark.slow
def test_events_and_stops_are_labelled_on_every_figure() -> None:
    log = _log(seconds=20.0)
    figs = [
        fm.draw_estimates(log, ["6dof", "linear"], EVENTS, "t", stops=DIVERGED),
        fm.draw_states(log, ["6dof", "linear"], EVENTS, "t", stops=DIVERGED),
        fm.draw_inputs(log, ["6dof", "linear"], UNITS, EVENTS, "t", DIVERGED, LIMITS),
    ]
    for fig in figs:
        top = _ax_texts(fig.axes[0])
        assert "t = 15 s: fault de loss (rho = 0.5), dc outage; R -> 0.01 I" in top
        assert "linear reference stopped: linear state diverged at t = 0.042 s" in top
        for ax in fig.axes:  # a line at the event and at the linear plant's stop
            xs = {float(np.asarray(ln.get_xdata())[0]) for ln in ax.lines if _vertical(ln)}
            assert {15.0, 0.042} <= xs


def test_the_events_are_labelled_from_the_scenario() -> None:
    from aftc_jsb.scenario.parse import load_scenario

    events = fm.scenario_events(load_scenario("paper-fig"))
    assert events == [(15.0, "fault de loss (rho = 0.5), dc outage; R -> 0.01 I (K_t re-learned)")]


def _vertical(line: Line2D) -> bool:
    x = np.asarray(line.get_xdata(), dtype=float)
    return x.size == 2 and x[0] == x[1]


def _horizontal_at(ax: Axes) -> set[float]:
    ys = set()
    for ln in ax.lines:
        y = np.asarray(ln.get_ydata(), dtype=float)
        if y.size == 2 and y[0] == y[1]:
            ys.add(round(float(y[0]), 6))
    return ys


def test_the_inputs_figure_draws_the_position_limits_and_shows_the_command() -> None:
    log = _log(seconds=60.0, linear_stop=None)
    both = {"6dof": "completed", "linear": "completed"}
    fig = fm.draw_inputs(log, ["6dof", "linear"], UNITS, EVENTS, "t", both, LIMITS)
    for ax, lim in zip(fig.axes, LIMITS, strict=True):
        assert {lim["min_dev"], lim["max_dev"]} <= _horizontal_at(ax)
        lo, hi = ax.get_ylim()
        assert lo < lim["min_dev"] and hi > lim["max_dev"]
    assert fig.axes[1].get_ylim()[1] > 82  # the 82 deg DLC command is on the axes
    labels = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert "position limits (aircraft)" in labels


def test_limits_come_from_the_run_info_as_json() -> None:
    from aftc_jsb.loop.runner import _input_limits

    lim = np.array([[-27.7, -8.0, -55.2], [18.3, 12.0, 44.8]])
    info = _input_limits(INPUTS, lim)
    assert json.loads(json.dumps(info)) == LIMITS
    assert _input_limits(INPUTS, None) is None


def _slow_states() -> Any:
    """paper-fig-slow's state ranges (with them 'dv [m/s]' was cut at the left edge)."""
    ranges = {"dv": (-0.22, 0.7), "dalpha": (-3.2, 0.55), "dq": (-6.9, 2.7)}
    ranges |= {"dtheta": (-2.2, 1.3), "dh": (0.0, 3.9)}
    log = _log(seconds=60.0, linear_stop=None)
    w = log["6dof.x_dv"].to_numpy()
    w = (w - w.min()) / np.ptp(w)
    for p in ("6dof", "linear"):
        for s, (a, b) in ranges.items():
            log[f"{p}.x_{s}"] = a + (b - a) * w
    return log


@pytest.mark.slow
@pytest.mark.parametrize("stops", [DIVERGED, BOTH_STOP], ids=["diverged", "both-stop"])
def test_every_label_is_inside_the_canvas(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, stops: dict[str, str]
) -> None:
    figs = _captured(monkeypatch, fm)
    log = _log(seconds=20.0) if stops is DIVERGED else _log(seconds=3.25, six_stop=390)
    slow = _slow_states()
    plants = ["6dof", "linear"]
    fm.figure_states(slow, plants, [15.0], "paper-fig-slow", tmp_path / "a.png")
    fm.figure_states(log, plants, EVENTS, "paper-fig", tmp_path / "b.png", stops=stops)
    fm.figure_estimates(log, plants, EVENTS, "paper-fig", tmp_path / "c.png", stops=stops)
    fm.figure_inputs(
        log, plants, UNITS, EVENTS, "paper-fig", tmp_path / "d.png", stops=stops, limits=LIMITS
    )
    assert len(figs) == 4
    for fig in figs:
        _assert_inside_canvas(fig)


@pytest.mark.slow
def test_stops_close_together_get_labels_that_do_not_overlap() -> None:
    log = _log(seconds=20.0, linear_stop=5, six_stop=6)
    stops = {"6dof": "ground at t = 0.050 s", "linear": "linear state diverged at t = 0.042 s"}
    events = [(0.0, "fault de outage"), (0.05, "R -> 0.01 I (K_t kept)"), *EVENTS]
    fig = fm.draw_states(log, ["6dof", "linear"], events, "t", stops=stops)
    r = renderer(fig)
    fig.canvas.draw()
    labels = [t for t in fig.axes[0].texts if " s: " in t.get_text() or "stopped" in t.get_text()]
    assert len(labels) == 5
    boxes = [Text.get_window_extent(t, r) for t in labels]  # the text, not its connector
    for i, a in enumerate(boxes):
        for b in boxes[i + 1 :]:
            assert not a.overlaps(b), (a, b)
    _assert_inside_canvas(fig)


def test_the_divergence_figure_title_is_not_clipped(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from aftc_jsb.experiments.compare import figures as cf

    figs = _captured(monkeypatch, cf)
    t = np.linspace(0, 20, 200)
    running = np.abs(np.sin(t))[:, None] * np.linspace(0.1, 1, 5)
    measure = {
        "t": t, "running": running, "ratio": running.max(axis=0), "first": [1.0] * 5,
        "running_r": None, "t_r": t, "ratio_r": None, "first_r": [math.nan] * 5,
    }  # fmt: skip
    title = (
        "paper-fig-slow-retrim: drift baseline, x(0) = 0, faults x1 (de loss, dc outage), "
        "linear model identified (discrete-log least squares, affine term)"
    )
    cf.figure_divergence(measure, 0.1, title, tmp_path / "d.png")
    (fig,) = figs
    _assert_inside_canvas(fig)
    r = renderer(fig)
    head = fig.axes[0].title.get_window_extent(r)
    assert not head.overlaps(fig.get_suptitle() and fig._suptitle.get_window_extent(r))
    assert all("[" in ax.get_ylabel() for ax in fig.axes)


def test_campaign_axes_have_units_and_no_value_markers_do_not_overlap() -> None:
    import aftc_jsb.experiments.campaign as c
    from aftc_jsb.experiments.campaign.plots import axis_label, draw_campaign

    spec = c.parse_spec({"base": "fault-loss", "grid": {"faults[0].rho": [0.2, 0.4]}})
    assert axis_label("faults[0].rho", spec) == "faults[0].rho [-]"
    assert axis_label("faults[0].onset_s", spec) == "faults[0].onset_s [s]"
    assert axis_label("6dof.dh.rms_after_fault", spec) == "6dof.dh.rms_after_fault [m]"
    assert axis_label("6dof.dc.rms_command", spec) == "6dof.dc.rms_command [deg]"
    assert axis_label("6dof.dp.total_variation_per_s", spec).endswith("[%/s]")
    assert axis_label("6dof.t_end_s", spec) == "6dof.t_end_s [s]"
    df = c.build_table(spec, c.expand(spec), {})
    df = pd.concat([df, df], ignore_index=True)  # two runs per level
    df["status"] = ["failed", "ok", "failed", "ok"]
    df["6dof.termination"] = ["", "ground at t = 1 s", "", "ground at t = 2 s"]
    df["6dof.final_norm"] = [np.nan, np.nan, np.nan, 2.0]
    fig = draw_campaign(df, spec)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "faults[0].rho [-]"
    assert ax.get_ylabel() == "6dof.final_norm [norm of x in paper units]"
    points = np.concatenate([col.get_offsets() for col in ax.collections])
    assert len(points) == 4
    assert len({(round(x, 9), round(y, 9)) for x, y in points}) == 4  # none on top of another
    _assert_inside_canvas(fig)


def test_a_run_passes_its_limits_stops_and_labelled_events_to_the_figures(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import dataclasses

    from aftc_jsb.analysis import run_files
    from aftc_jsb.learning.bundle import ModelBundle
    from aftc_jsb.loop.runner import run
    from aftc_jsb.scenario.parse import load_scenario

    calls: dict[str, dict[str, Any]] = {}
    for name in ("figure_estimates", "figure_states", "figure_inputs"):

        def record(*args: Any, _name: str = name, **kwargs: Any) -> Path:
            calls[_name] = {"args": args, **kwargs}
            return tmp_path / f"{_name}.png"

        monkeypatch.setattr(run_files, name, record)
    sc = dataclasses.replace(load_scenario("paper-fig"), duration_s=0.5)
    result = run(sc, bundle=ModelBundle.open("data/cvf"))
    limits = result.info["input_limits"]
    assert [d["input"] for d in limits] == list(sc.input_names)
    dc = limits[1]
    assert dc["max_dev"] - dc["min_dev"] == pytest.approx(20.0)  # the DLC's 0-20 deg range
    run_files.save_run(result, tmp_path)
    assert calls["figure_inputs"]["limits"] == limits
    assert "linear state diverged" in calls["figure_states"]["stops"]["linear"]
    assert calls["figure_estimates"]["args"][2] == fm.scenario_events(sc)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["info"]["input_limits"] == limits
