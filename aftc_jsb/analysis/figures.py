"""Figures: the paper's Figure 1 (k4_hat, k5_hat) and Figure 2 (states) for both plants, the
inputs of a run, and the identification comparison (modes and step responses).

Every figure is a :class:`matplotlib.figure.Figure` (no pyplot state; importing this module
leaves the matplotlib backend as it was), saved atomically as PNG.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from aftc_jsb.analysis.figmarks import (
    EVENT_STYLE,
    LIMIT_STYLE,
    STOP_STYLE,
    Event,
    Marks,
    Series,
    draw_marks,
    input_limits,
    label_marks,
    run_marks,
    scale_panel,
    scenario_events,
)

__all__ = [
    "STYLE",
    "draw_estimates",
    "draw_inputs",
    "draw_states",
    "figure_estimates",
    "figure_identification",
    "figure_inputs",
    "figure_states",
    "finish_run_figure",
    "plot_input",
    "plot_signal",
    "run_marks",
    "save_figure",
    "wrap_title",
    "scenario_events",
]
from aftc_jsb.atomic import write_atomic
from aftc_jsb.plant.coords import STATE_LABELS, STATE_NAMES, STATE_UNITS

STYLE: dict[str, dict[str, Any]] = {
    "6dof": {"color": "C0", "label": "JSBSim 6-DOF"},
    "linear": {"color": "C1", "label": "linear reference", "linestyle": "--"},
    "continuous": {"color": "C2", "label": "continuous linear (the paper's setting)",
                   "linestyle": "-."},
}  # fmt: skip


def wrap_title(title: str, width: int = 90) -> str:
    """A long title broken into lines (a one-line title wider than the figure is clipped)."""
    return "\n".join(textwrap.wrap(title, width)) or title


def save_figure(fig: Figure, path: str | Path, dpi: int = 110) -> Path:
    """Write ``fig`` as a PNG at ``path`` atomically."""
    return write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=dpi))


def _names(plants: Sequence[str]) -> dict[str, str]:
    return {p: str(STYLE.get(p, {}).get("label", p)) for p in plants}


def _colours(plants: Sequence[str]) -> dict[str, str]:
    return {p: str(STYLE.get(p, {}).get("color", "k")) for p in plants}


def _column(log: pd.DataFrame, key: str) -> np.ndarray:
    return log[key].to_numpy(dtype=float) if key in log else np.full(len(log), np.nan)


def plot_signal(ax: Axes, log: pd.DataFrame, marks: Marks, key: str, unit: str = "") -> None:
    """One signal of every plant, scaled to the reference plants, with the run's marks."""
    t = log["t"].to_numpy(dtype=float)
    plants = [p for p in marks.plants if f"{p}.{key}" in log]
    for p in plants:
        ax.plot(t, _column(log, f"{p}.{key}"), **STYLE[p])
    core = [_column(log, f"{p}.{key}") for p in marks.reference]
    series = [Series(STYLE[p]["label"], t, _column(log, f"{p}.{key}")) for p in plants]
    ax.set_xlim(*marks.xlim())
    scale_panel(ax, core, series, unit)
    ax.grid(alpha=0.3)
    draw_marks(ax, marks, _colours(plants))


def finish_run_figure(
    fig: Figure,
    axes: Sequence[Axes],
    marks: Marks,
    title: str,
    extra: Sequence[Any] = (),
    title_size: float | None = None,
) -> None:
    """x label, one legend below the panels (plants, events, stops, limits), the suptitle
    and the labels of the events and stops above the top panel."""
    axes[-1].set_xlabel("t [s]")
    handles, labels = axes[0].get_legend_handles_labels()
    proxies = list(extra)
    if any(t <= marks.t_end for t, _ in marks.events):
        proxies.append(Line2D([], [], label="event (labelled above)", **EVENT_STYLE))
    for p in marks.stops:
        style = {"color": _colours([p])[p], **STOP_STYLE}
        proxies.append(Line2D([], [], label=f"{_names([p])[p]} stopped", **style))
    handles += proxies
    labels += [h.get_label() for h in proxies]
    fig.legend(handles, labels, loc="outside lower center", ncols=min(4, len(handles)), fontsize=8)
    fig.suptitle(wrap_title(title), fontsize=title_size)
    label_marks(fig, axes[0], marks, _names(list(STYLE)))


def draw_estimates(
    log: pd.DataFrame,
    plants: Sequence[str],
    events: Sequence[float | Event],
    title: str,
    stops: Mapping[str, str] | None = None,
) -> Figure:
    """Paper Figure 1 on a Figure: k4_hat and k5_hat against time, both plants."""
    marks = run_marks(log, plants, events, stops)
    fig = Figure(figsize=(8, 6), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    for ax, key in zip(axes, ("k4_hat", "k5_hat"), strict=True):
        plot_signal(ax, log, marks, key)
        ax.set_ylabel(key)
    finish_run_figure(fig, axes, marks, f"{title}: adaptive estimates (paper Fig. 1)")
    return fig


def figure_estimates(
    log: pd.DataFrame,
    plants: Sequence[str],
    events: Sequence[float | Event],
    title: str,
    path: Path,
    *,
    stops: Mapping[str, str] | None = None,
) -> Path:
    """Paper Figure 1 (k4_hat, k5_hat) saved at ``path``; ``events``: (t, label) or times,
    ``stops``: each plant's termination (``RunResult.terminations``)."""
    return save_figure(draw_estimates(log, plants, events, title, stops), path)


def draw_states(
    log: pd.DataFrame,
    plants: Sequence[str],
    events: Sequence[float | Event],
    title: str,
    stops: Mapping[str, str] | None = None,
) -> Figure:
    """Paper Figure 2 on a Figure: the five states against time, both plants."""
    marks = run_marks(log, plants, events, stops)
    fig = Figure(figsize=(8, 10.5), layout="constrained")
    axes = fig.subplots(5, 1, sharex=True)
    for ax, name, unit, label in zip(axes, STATE_NAMES, STATE_UNITS, STATE_LABELS, strict=True):
        plot_signal(ax, log, marks, f"x_{name}", unit)
        ax.set_ylabel(f"{name} [{unit}]")
        ax.set_title(label, fontsize=8, loc="left")
    finish_run_figure(fig, axes, marks, f"{title}: states (paper Fig. 2)")
    return fig


def figure_states(
    log: pd.DataFrame,
    plants: Sequence[str],
    events: Sequence[float | Event],
    title: str,
    path: Path,
    *,
    stops: Mapping[str, str] | None = None,
) -> Path:
    """Paper Figure 2 (the states) saved at ``path``; arguments as :func:`figure_estimates`."""
    return save_figure(draw_states(log, plants, events, title, stops), path)


def plot_input(
    ax: Axes, log: pd.DataFrame, marks: Marks, name: str, unit: str, lim: tuple[float, float]
) -> None:
    """Commanded (solid) and applied (dotted) input of every plant, the position limits."""
    t = log["t"].to_numpy(dtype=float)
    plants = [p for p in marks.plants if f"{p}.ucmd_{name}" in log]
    series = []
    for p in plants:
        cmd, applied = _column(log, f"{p}.ucmd_{name}"), _column(log, f"{p}.u_{name}")
        ax.plot(t, cmd, lw=0.8, **STYLE[p])
        st = {**STYLE[p], "label": STYLE[p]["label"] + " applied", "alpha": 0.7, "linestyle": ":"}
        ax.plot(t, applied, lw=1.0, **st)
        series += [Series(STYLE[p]["label"] + " command", t, cmd), Series(st["label"], t, applied)]
    known = [v for v in lim if math.isfinite(v)]
    for v in known:
        ax.axhline(v, **LIMIT_STYLE)
    ref = [_column(log, f"{p}.u_{name}") for p in marks.reference]
    if not known:
        ref += [_column(log, f"{p}.ucmd_{name}") for p in marks.reference]
    ax.set_xlim(*marks.xlim())
    scale_panel(ax, [*ref, np.array(known)], series, unit, reach=4.0 if known else 0.5)
    ax.grid(alpha=0.3)
    draw_marks(ax, marks, _colours(plants))


def draw_inputs(
    log: pd.DataFrame,
    plants: Sequence[str],
    inputs: Mapping[str, str],
    events: Sequence[float | Event],
    title: str,
    stops: Mapping[str, str] | None = None,
    limits: Sequence[Mapping[str, Any]] | None = None,
) -> Figure:
    """Commanded and applied inputs of both plants on a Figure, with the position limits;
    ``inputs``: the inputs drawn, in order, each with its unit."""
    marks = run_marks(log, plants, events, stops)
    lims = input_limits(limits)
    fig = Figure(figsize=(8, 2.3 * len(inputs) + 1.8), layout="constrained")
    axes = list(np.atleast_1d(fig.subplots(len(inputs), 1, sharex=True)))
    for ax, (name, unit) in zip(axes, inputs.items(), strict=True):
        plot_input(ax, log, marks, name, unit, lims.get(name, (math.nan, math.nan)))
        ax.set_ylabel(f"{name} [{unit}]")
    extra = [Line2D([], [], label="position limits (aircraft)", **LIMIT_STYLE)] if lims else []
    finish_run_figure(fig, axes, marks, f"{title}: inputs (deviation from trim)", extra)
    return fig


def figure_inputs(
    log: pd.DataFrame,
    plants: Sequence[str],
    inputs: Mapping[str, str],
    events: Sequence[float | Event],
    title: str,
    path: Path,
    *,
    stops: Mapping[str, str] | None = None,
    limits: Sequence[Mapping[str, Any]] | None = None,
) -> Path:
    """Commanded and applied inputs saved at ``path``; ``inputs``: the inputs drawn, in order,
    each with its unit; ``limits``: ``RunResult.info['input_limits']`` (per input: min_dev,
    max_dev from trim), drawn as dashed lines."""
    fig = draw_inputs(log, plants, inputs, events, title, stops, limits)
    return save_figure(fig, path)


def figure_identification(
    eig: dict[str, np.ndarray],
    steps: dict[str, np.ndarray],
    t: np.ndarray,
    input_label: str,
    title: str,
    path: Path,
) -> Path:
    """Eigenvalues of each model and one step response of each model with the 6-DOF."""
    fig = Figure(figsize=(11, 8), layout="constrained")
    grid = fig.add_gridspec(5, 2, width_ratios=[1, 1.4])
    ax_eig = fig.add_subplot(grid[:, 0])
    markers = {"jacobian": "o", "identified": "x", "jsbsim": "+"}
    for name, ev in eig.items():
        ax_eig.scatter(ev.real, ev.imag, marker=markers.get(name, "s"), s=60, label=name)
    ax_eig.axvline(0, color="0.5", lw=0.8)
    ax_eig.set_xlabel("real [1/s]")
    ax_eig.set_ylabel("imag [rad/s]")
    ax_eig.set_title("eigenvalues of A")
    ax_eig.grid(alpha=0.3)
    ax_eig.legend()
    for i, (name, unit) in enumerate(zip(STATE_NAMES, STATE_UNITS, strict=True)):
        ax = fig.add_subplot(grid[i, 1])
        for label, X in steps.items():
            ls = "-" if label == "6-DOF" else "--"
            ax.plot(t, X[:, i], ls, label=label)
        ax.set_ylabel(f"{name} [{unit}]", fontsize=8)
        ax.grid(alpha=0.3)
        if i == 0:
            ax.set_title(f"response to a {input_label} step", fontsize=9)
            ax.legend(fontsize=7)
    fig.suptitle(title)
    return save_figure(fig, path)
