"""The comparison's figures: overlaid trajectories, running divergence, divergence vs scale.

Drawn on :class:`matplotlib.figure.Figure` objects (no pyplot state, the backend untouched)
and saved atomically.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import NullFormatter

from aftc_jsb.analysis.figmarks import LIMIT_STYLE, input_limits
from aftc_jsb.analysis.figures import (
    finish_run_figure,
    plot_input,
    plot_signal,
    run_marks,
    save_figure,
    scenario_events,
    wrap_title,
)
from aftc_jsb.loop.outputs import RunResult
from aftc_jsb.plant.coords import STATE_LABELS, STATE_NAMES, STATE_UNITS
from aftc_jsb.plant.sim import load_profile


def figure_trajectories(result: RunResult, title: str, path: Path) -> Path:
    """Every state (paper order and units) and input of both plants, overlaid, with the
    labelled events, each plant's stop, the position limits, and the axes scaled to the
    plant that stayed in the envelope."""
    sc, log = result.scenario, result.log
    inputs = load_profile(sc.aircraft).inputs
    rows = len(STATE_NAMES) + len(inputs)
    fig = Figure(figsize=(8.5, 1.6 * rows + 1.6), layout="constrained")
    axes = fig.subplots(rows, 1, sharex=True)
    marks = run_marks(log, result.plants, scenario_events(sc), result.terminations)
    lims = input_limits(result.info.get("input_limits"))
    for ax, name, unit, label in zip(axes, STATE_NAMES, STATE_UNITS, STATE_LABELS, strict=False):
        plot_signal(ax, log, marks, f"x_{name}", unit)
        ax.set_ylabel(f"{name} [{unit}]", fontsize=8)
        ax.set_title(label, fontsize=7, loc="left")
    for ax, ch in zip(axes[len(STATE_NAMES) :], inputs, strict=True):
        plot_input(ax, log, marks, ch.name, ch.unit, lims.get(ch.name, (math.nan, math.nan)))
        ax.set_ylabel(f"{ch.name} [{ch.unit}]", fontsize=8)
        ax.set_title(f"{ch.label} (command; dotted: applied)", fontsize=7, loc="left")
    for ax in axes:
        ax.tick_params(labelsize=7)
    extra = [Line2D([], [], label="position limits (aircraft)", **LIMIT_STYLE)] if lims else []
    finish_run_figure(fig, axes, marks, title, extra, title_size=9)
    return save_figure(fig, path, dpi=100)


def figure_divergence(measure: Mapping[str, Any], threshold: float, title: str, path: Path) -> Path:
    """Running divergence per state, the threshold and its first crossing."""
    fig = Figure(figsize=(8.5, 9), layout="constrained")
    axes = fig.subplots(len(STATE_NAMES), 1, sharex=True)
    for i, (ax, name) in enumerate(zip(axes, STATE_NAMES, strict=True)):
        curves = [("raw", measure["t"], measure["running"], measure["ratio"], measure["first"])]
        if measure["running_r"] is not None:
            curves.append(
                (
                    "drift removed",
                    measure["t_r"],
                    measure["running_r"],
                    measure["ratio_r"],
                    measure["first_r"],
                )
            )
        for (label, t, running, ratio, first), ls in zip(curves, ("-", "--"), strict=False):
            if len(t):
                y = np.clip(running[:, i], 1e-4, None)
                ax.semilogy(t, y, ls, lw=0.9, label=f"{label}: max {100 * ratio[i]:.3g} %")
            if math.isfinite(first[i]):
                ax.axvline(first[i], color="C3", lw=0.8, ls=ls)
        ax.axhline(threshold, color="C3", lw=0.8, alpha=0.6)
        ax.set_ylabel(f"{name} [-]", fontsize=8)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
        ax.legend(loc="lower right", fontsize=7)
    axes[0].set_title(
        f"|x_6dof - x_lin| / max|x_6dof| per state; red: {100 * threshold:g} % and first crossing",
        fontsize=8,
    )
    axes[-1].set_xlabel("t [s] (frames both plants flew)")
    fig.suptitle(wrap_title(title), fontsize=9)
    return save_figure(fig, path, dpi=100)


def figure_scale_sweep(
    table: pd.DataFrame, model: str, threshold: float, title: str, path: Path
) -> Path:
    """Divergence against the x(0) scale (log-log), one panel per fault setting."""
    sub = table[(table["model"] == model) & ~table["baseline"]]
    settings = list(dict.fromkeys(sub["faults"]))
    prefixes = [("div_", "raw")]
    if sub[[f"divr_{s}" for s in STATE_NAMES]].notna().any().any():
        prefixes.append(("divr_", "drift removed"))
    fig = Figure(figsize=(4.8 * len(settings), 3.8 * len(prefixes)), layout="constrained")
    axes = fig.subplots(len(prefixes), len(settings), squeeze=False)
    for c, setting in enumerate(settings):
        rows = sub[sub["faults"] == setting].sort_values("scale")
        for r, (prefix, label) in enumerate(prefixes):
            ax = axes[r][c]
            for i, name in enumerate(STATE_NAMES):
                y = rows[f"{prefix}{name}"].to_numpy(float)
                ax.loglog(rows["scale"], np.clip(y, 1e-6, 1e6), "o-", color=f"C{i}", label=name)
            ax.axhline(threshold, color="C3", lw=0.9, ls="--")
            ax.set_xticks(list(rows["scale"]))
            ax.set_xticklabels([f"{a:g}" for a in rows["scale"]])
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.set_title(f"{setting}: {label}", fontsize=9)
            ax.set_xlabel("x(0) scale a (x0 -> a x0)")
            ax.set_ylabel("max|x6 - xl| / max|x6| [-]")
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=7)
    fig.suptitle(wrap_title(title), fontsize=10)
    return save_figure(fig, path, dpi=100)
