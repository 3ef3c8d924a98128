"""Figures: the paper's Figure 1 (k4_hat, k5_hat) and Figure 2 (states) for both plants, the
inputs of a run, and the identification comparison (modes and step responses).

Every figure is a :class:`matplotlib.figure.Figure` (no pyplot state; importing this module
leaves the matplotlib backend as it was), saved atomically as PNG.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from aftc_jsb.atomic import write_atomic
from aftc_jsb.plant.coords import STATE_LABELS, STATE_NAMES, STATE_UNITS

STYLE = {
    "6dof": {"color": "C0", "label": "JSBSim 6-DOF"},
    "linear": {"color": "C1", "label": "linear reference", "linestyle": "--"},
}


def save_figure(fig: Figure, path: str | Path, dpi: int = 110) -> Path:
    """Write ``fig`` as a PNG at ``path`` atomically."""
    return write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=dpi))


def _mark_events(ax: Axes, events: Sequence[float]) -> None:
    for t in events:
        ax.axvline(t, color="0.5", lw=0.8, ls=":")


def figure_estimates(
    log: pd.DataFrame, plants: Sequence[str], events: Sequence[float], title: str, path: Path
) -> Path:
    """Paper Figure 1: k4_hat and k5_hat against time, both plants."""
    fig = Figure(figsize=(8, 5.5))
    axes = fig.subplots(2, 1, sharex=True)
    for ax, key in zip(axes, ("k4_hat", "k5_hat"), strict=True):
        for p in plants:
            ax.plot(log["t"], log[f"{p}.{key}"], **STYLE[p])
        ax.set_ylabel(key)
        ax.grid(alpha=0.3)
        _mark_events(ax, events)
    axes[0].legend(loc="best")
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{title}: adaptive estimates (paper Fig. 1)")
    fig.tight_layout()
    return save_figure(fig, path)


def figure_states(
    log: pd.DataFrame, plants: Sequence[str], events: Sequence[float], title: str, path: Path
) -> Path:
    """Paper Figure 2: the five states against time, both plants."""
    fig = Figure(figsize=(8, 10))
    axes = fig.subplots(5, 1, sharex=True)
    for ax, name, unit, label in zip(axes, STATE_NAMES, STATE_UNITS, STATE_LABELS, strict=True):
        for p in plants:
            ax.plot(log["t"], log[f"{p}.x_{name}"], **STYLE[p])
        ax.set_ylabel(f"{name} [{unit}]")
        ax.set_title(label, fontsize=8, loc="left")
        ax.grid(alpha=0.3)
        _mark_events(ax, events)
    axes[0].legend(loc="best")
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"{title}: states (paper Fig. 2)")
    fig.tight_layout()
    return save_figure(fig, path)


def figure_inputs(
    log: pd.DataFrame,
    plants: Sequence[str],
    inputs: Sequence[str],
    units: Mapping[str, str],
    events: Sequence[float],
    title: str,
    path: Path,
) -> Path:
    """Commanded and applied inputs, both plants."""
    fig = Figure(figsize=(8, 2.2 * len(inputs) + 1))
    axes = fig.subplots(len(inputs), 1, sharex=True)
    for ax, name in zip(np.atleast_1d(axes), inputs, strict=True):
        for p in plants:
            ax.plot(log["t"], log[f"{p}.ucmd_{name}"], lw=0.8, **STYLE[p])
            st = {
                **STYLE[p],
                "label": STYLE[p]["label"] + " applied",
                "alpha": 0.6,
                "linestyle": ":",
            }
            ax.plot(log["t"], log[f"{p}.u_{name}"], lw=0.8, **st)
        ax.set_ylabel(f"{name} [{units.get(name, '')}]")
        ax.grid(alpha=0.3)
        _mark_events(ax, events)
    np.atleast_1d(axes)[0].legend(loc="best", fontsize=7)
    np.atleast_1d(axes)[-1].set_xlabel("t [s]")
    fig.suptitle(f"{title}: inputs (deviation from trim)")
    fig.tight_layout()
    return save_figure(fig, path)


def figure_identification(
    eig: dict[str, np.ndarray],
    steps: dict[str, dict[str, np.ndarray]],
    t: np.ndarray,
    input_label: str,
    title: str,
    path: Path,
) -> Path:
    """Eigenvalues of each model and one step response of each model with the 6-DOF."""
    fig = Figure(figsize=(11, 8))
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
    fig.tight_layout()
    return save_figure(fig, path)
