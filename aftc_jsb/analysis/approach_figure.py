"""The final approach seen from the side, relative to the deck.

Two panels, x (ft from the ramp) against z (ft above the mean deck): the whole approach and a
zoom of the last few hundred feet. Drawn: the stabilised glide slope through the intended
touchdown point, the deck surface at the touchdown (or the log's end), the ramp, the wires,
the hook's path, the touchdown or strike point with its sink rate and outcome, and the ramp
clearance. A :class:`matplotlib.figure.Figure` (no pyplot state), saved atomically as PNG.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from aftc_jsb.atomic import write_atomic
from aftc_jsb.carrier.landing import ApproachTrack, DeckGeometry, LandingResult
from aftc_jsb.validate import finite

Style = dict[str, Any]  # matplotlib keyword arguments
HOOK_STYLE: Style = {"color": "C0", "lw": 1.6, "label": "hook path"}
GLIDE_STYLE: Style = {"color": "C2", "lw": 1.0, "ls": "--", "label": "stabilised glide slope"}
DECK_STYLE: Style = {"color": "0.25", "lw": 2.4, "label": "deck surface"}
MEAN_DECK_STYLE: Style = {"color": "0.6", "lw": 0.8, "ls": ":", "label": "mean deck plane"}
OUTCOME_COLOURS = {"trap": "C2", "bolter": "C1", "ramp strike": "C3", "wave-off": "C4"}
ZOOM_BEHIND_FT = 300.0  # the zoom shows this much behind the ramp
ZOOM_AHEAD_FT = 60.0  # and this much beyond the last wire (or the event): ~650 ft in all


def _event_time(track: ApproachTrack, result: LandingResult) -> float:
    """The touchdown / strike time, else the log's end."""
    return result.time_s if math.isfinite(result.time_s) else float(track.t[-1])


def _deck_line(track: ApproachTrack, deck: DeckGeometry, t_ref: float) -> tuple[np.ndarray, ...]:
    """The deck surface (a plane through the ramp at the deck's pitch) at time t_ref."""
    ramp_z = float(np.interp(t_ref, track.t, track.ramp_z_ft))
    pitch = math.radians(float(np.interp(t_ref, track.t, track.deck_pitch_deg)))
    x = np.array([0.0, deck.landing_area_end_x_ft])
    return x, ramp_z + x * math.tan(pitch)


def _draw_panel(
    ax: Axes, track: ApproachTrack, deck: DeckGeometry, result: LandingResult, gs_deg: float
) -> None:
    """One panel: glide slope, deck, ramp, wires, hook path, event and clearance marks."""
    t_ref = _event_time(track, result)
    x_gs = np.array([min(float(track.hook_x_ft.min()), -ZOOM_BEHIND_FT), deck.touchdown_x_ft])
    ax.plot(x_gs, (deck.touchdown_x_ft - x_gs) * math.tan(math.radians(gs_deg)), **GLIDE_STYLE)
    ax.axhline(0.0, **MEAN_DECK_STYLE)
    x_deck, z_deck = _deck_line(track, deck, t_ref)
    ax.plot(x_deck, z_deck, **DECK_STYLE)
    slope = (z_deck[1] - z_deck[0]) / (x_deck[1] - x_deck[0])
    ax.plot([0.0, 0.0], [z_deck[0] - 15.0, z_deck[0]], color="0.25", lw=2.4)  # the stern
    ax.plot([0.0], [z_deck[0]], "s", color="0.1", ms=5, label="ramp")
    wires = np.asarray(deck.wires_x_ft)
    ax.plot(wires, z_deck[0] + slope * wires, "|", color="k", ms=12, mew=2, label="wires")
    for number, x_w in enumerate(wires, start=1):
        style: Style = {"fontweight": "bold"} if number == deck.target_wire else {}
        ax.annotate(str(number), (x_w, z_deck[0] + slope * x_w), xytext=(0, -14),
                    textcoords="offset points", ha="center", fontsize=7, **style)  # fmt: skip
    ax.plot(track.hook_x_ft, track.hook_z_ft, **HOOK_STYLE)
    _mark_event(ax, track, result)
    _mark_clearance(ax, result)
    ax.set_xlabel("distance from the ramp, x [ft]")
    ax.set_ylabel("height above mean deck, z [ft]")
    ax.grid(alpha=0.3)


def _mark_event(ax: Axes, track: ApproachTrack, result: LandingResult) -> None:
    """The touchdown or strike point, annotated with the sink rate and the outcome."""
    colour = OUTCOME_COLOURS.get(result.outcome, "k")
    if not math.isfinite(result.time_s):
        ax.plot([track.hook_x_ft[-1]], [track.hook_z_ft[-1]], "o", color=colour, mfc="none",
                label=f"log end ({result.outcome})")  # fmt: skip
        return
    z = float(np.interp(result.time_s, track.t, track.hook_z_ft))
    x = result.touchdown_from_ramp_ft
    wire = f", wire {result.wire_engaged}" if result.wire_engaged is not None else ""
    text = f"{result.outcome}{wire}\nx = {x:.0f} ft, sink {result.sink_rate_fps:.1f} ft/s"
    if result.hard_landing:
        text += " (hard)"
    ax.plot([x], [z], "o", color=colour, ms=7, label=result.outcome)
    ax.annotate(text, (x, z), xytext=(12, 18), textcoords="offset points", fontsize=7,
                color=colour, arrowprops={"arrowstyle": "-", "color": colour})  # fmt: skip


def _mark_clearance(ax: Axes, result: LandingResult) -> None:
    """The hook-to-ramp clearance as a bar at x = 0."""
    ramp = result.ramp
    if ramp is None:
        return
    colour = "C3" if result.ramp_clearance_below_minimum else "0.3"
    ax.plot([0.0, 0.0], [ramp.ramp_z_ft, ramp.hook_z_ft], color=colour, lw=1.2, marker="_")
    ax.annotate(f"clearance {ramp.clearance_ft:.1f} ft", (0.0, ramp.hook_z_ft), xytext=(-8, 6),
                textcoords="offset points", ha="right", fontsize=7, color=colour)  # fmt: skip


def _zoom(ax: Axes, track: ApproachTrack, deck: DeckGeometry, result: LandingResult) -> None:
    """Limit a panel to the last few hundred feet around the ramp and the wires."""
    x_event = result.touchdown_from_ramp_ft
    ahead = max(deck.wires_x_ft[-1], x_event if math.isfinite(x_event) else -math.inf)
    lo, hi = -ZOOM_BEHIND_FT, ahead + ZOOM_AHEAD_FT
    inside = (track.hook_x_ft >= lo) & (track.hook_x_ft <= hi)
    z = track.hook_z_ft[inside] if inside.any() else np.array([0.0])
    ax.set_xlim(lo, hi)
    ax.set_ylim(min(-20.0, float(z.min()) - 5.0), max(40.0, float(z.max()) + 5.0))
    ax.set_title(f"last {hi - lo:.0f} ft", fontsize=9, loc="left")


def approach_figure(
    track: ApproachTrack,
    deck: DeckGeometry,
    result: LandingResult,
    glide_slope_deg: float,
    title: str = "",
) -> Figure:
    """The side view of the approach relative to the deck: the whole of it and a zoom."""
    gs_deg = finite("glide_slope_deg", glide_slope_deg)
    fig = Figure(figsize=(9, 7.5), layout="constrained")
    whole, zoom = fig.subplots(2, 1)
    for ax in (whole, zoom):
        _draw_panel(ax, track, deck, result, gs_deg)
    whole.set_title("whole approach", fontsize=9, loc="left")
    _zoom(zoom, track, deck, result)
    handles, labels = zoom.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=4, fontsize=8)
    head = title or "final approach"
    heading = f"{head}: {result.outcome} - {result.reason}"
    fig.suptitle("\n".join(textwrap.wrap(heading, 90)) or heading, fontsize=10)
    return fig


def save_approach_figure(fig: Figure, path: str | Path, dpi: int = 110) -> Path:
    """Write the approach figure as a PNG at ``path`` atomically."""
    return write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=dpi))
