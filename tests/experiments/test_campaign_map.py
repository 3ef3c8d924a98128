"""The paper's rate map: the shipped spec parses into the intended grid (tied
r4 = r5, log-spaced values, both plants at 120 Hz), the tied and generated grid entries are
validated, the chattering figure, and the heat maps drawn from a small table and from a 2 x 2
subset run."""

from __future__ import annotations

import copy
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from aftc_jsb.analysis.metrics import chatter_reversals_per_s
from aftc_jsb.errors import AftcError
from aftc_jsb.experiments.campaign import (
    CampaignSettings,
    RegionCriteria,
    classify,
    draw_map,
    expand,
    load_spec,
    parse_spec,
    plot_maps,
    region_summary,
    run_campaign,
)
from aftc_jsb.experiments.campaign.heatmap import DEFAULT_PANELS, REGIONS, map_files

SPEC = Path(__file__).resolve().parents[2] / "data" / "campaigns" / "paper-rates-map.toml"
TIED = "law.r4=r5"


def _log_spaced(values: list[float], lo: float, hi: float, n: int) -> None:
    v = np.asarray(values, dtype=float)
    assert len(v) == n and v[0] == lo and v[-1] == hi
    ratios = v[1:] / v[:-1]
    assert np.allclose(ratios, (hi / lo) ** (1 / (n - 1)), rtol=1e-9)


def test_the_shipped_map_spec_is_the_intended_grid() -> None:
    spec = load_spec(SPEC)
    assert spec.name == "paper-rates-map" and Path(spec.base).stem == "paper-fig"
    assert spec.plant == "both" and spec.plants == ("6dof", "linear")
    assert spec.parameters == [TIED, "law.gamma"] and spec.tied == {TIED: ["law.r4", "law.r5"]}
    _log_spaced(spec.grid[TIED], 1e-4, 20.0, 9)
    _log_spaced(spec.grid["law.gamma"], 1e-3, 1.0, 7)
    runs = expand(spec)
    assert len(runs) == spec.size == 63
    pairs = set()
    for r in runs:
        law = r.scenario["law"]
        assert law["r4"] == law["r5"] == r.parameters[TIED]
        assert law["gamma"] == r.parameters["law.gamma"]
        assert r.scenario["rate_hz"] == 120.0
        pairs.add((law["r4"], law["gamma"]))
    assert len(pairs) == 63
    assert spec.plot.maps == DEFAULT_PANELS
    assert map_files(spec) == ("map_6dof.png", "map_linear.png")
    assert spec.to_dict()["tied"] == {TIED: ["law.r4", "law.r5"]}


BASE: dict[str, Any] = {"name": "m", "base": "paper-fig", "plant": "linear"}


def _spec(grid: dict[str, Any], **extra: Any) -> Any:
    return parse_spec({**copy.deepcopy(BASE), "grid": grid, **extra})


def test_tied_and_generated_grid_entries() -> None:
    spec = _spec(
        {
            "r": {"paths": ["law.r4", "law.r5"], "values": [0.1, 2.0]},
            "law.gamma": {"linspace": [0.0, 1.0, 3]},
        }
    )
    assert spec.grid == {"r": [0.1, 2.0], "law.gamma": [0.0, 0.5, 1.0]}
    assert [(r.scenario["law"]["r4"], r.scenario["law"]["r5"]) for r in expand(spec)][::3] == [
        (0.1, 0.1),
        (2.0, 2.0),
    ]
    single = _spec({"law.eps": {"logspace": [0.5, 0.5, 1]}})
    assert single.grid == {"law.eps": [0.5]} and single.tied == {}


@pytest.mark.parametrize(
    ("grid", "message"),
    [
        ({"r": {"paths": "law.r4", "values": [1.0]}}, 'grid."r".paths: expected a list of dis'),
        ({"r": {"paths": ["law.r4", "law.r4"], "values": [1.0]}}, "list of distinct key paths"),
        ({"r": {"paths": ["law.r4", "law.r9"], "values": [1.0]}}, "'law.r9': not in the base"),
        ({"r": {"paths": ["law.r4", "law.kind"], "values": [1.0]}}, "expected string values"),
        ({"r": {"paths": ["law.r4"], "values": []}}, 'grid."r".values: expected a non-empty'),
        ({"r": {"paths": ["law.r4"]}}, "expected one of values, logspace, linspace; got none"),
        (
            {"r": {"paths": ["law.r4"], "values": [1.0], "logspace": [1, 2, 2]}},
            "got ['values', 'logspace']",
        ),
        ({"r": {"paths": ["law.r4"], "steps": [1.0]}}, "unknown key(s) steps"),
        ({"law.r4": {"logspace": [0.0, 1.0, 3]}}, "expected lo > 0 and hi > 0"),
        ({"law.r4": {"logspace": [1e-3, 1.0]}}, "expected [lo, hi, n]"),
        ({"law.r4": {"linspace": [0.0, 1.0, 0]}}, "an integer n >= 1"),
        ({"law.r4": {"rho": 1}}, "expected a list of values, got a table"),
        (
            {"r": {"paths": ["law.r4", "law.r5"], "values": [1.0]}, "law.r5": [2.0]},
            'overlaps parameter "r"',
        ),
    ],
)
def test_bad_tied_or_generated_grid_entries(grid: dict[str, Any], message: str) -> None:
    with pytest.raises(AftcError) as err:
        _spec(grid)
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("plot", "message"),
    [
        ({"maps": ["dh.rms"]}, "plot.maps: unknown panel 'dh.rms'"),
        ({"maps": "yes"}, "plot.maps: expected true or a list"),
    ],
)
def test_bad_map_settings(plot: dict[str, Any], message: str) -> None:
    grid = {"law.r4": [1.0], "law.gamma": [0.1]}
    with pytest.raises(AftcError, match=message.replace("(", r"\(").replace(".", r"\.")):
        _spec(grid, plot=plot)
    with pytest.raises(AftcError, match="needs two"):
        _spec({"law.r4": [1.0]}, plot={"maps": True})


def test_chatter_reversals_per_s() -> None:
    dt = 1 / 120
    flip = np.tile([0.0, 1.0], 60)  # 120 frames, direction reversed every frame
    assert chatter_reversals_per_s(flip, dt) == pytest.approx(118.0)
    assert chatter_reversals_per_s(np.linspace(0, 1, 120), dt) == 0.0
    slow = np.sin(2 * np.pi * 1.0 * np.arange(1200) * dt)  # 1 Hz: two reversals a second
    assert chatter_reversals_per_s(slow, dt) == pytest.approx(2.0, abs=0.15)
    assert chatter_reversals_per_s(np.array([1.0, np.nan]), dt) == 0.0
    assert chatter_reversals_per_s(np.full(50, 3.0), dt) == 0.0  # no step: no reversal


def _table(spec: Any) -> pd.DataFrame:
    """A hand-made 2 x 2 table: r = 1e-3 stable (k5 x2 at gamma 0.01 and smooth), r = 10
    unstable; one failed run."""
    rows = []
    for r in spec.grid[TIED]:
        for g in spec.grid["law.gamma"]:
            row: dict[str, Any] = {"run_id": f"r{len(rows)}", "status": "ok", "error": "None"}
            row.update({TIED: r, "law.gamma": g})
            for p in spec.plants:
                done = r < 1.0
                row[f"{p}.termination"] = "completed" if done else "envelope: |dalpha| > 6"
                row[f"{p}.t_end_s"] = 60.0 if done else 3.2
                row[f"{p}.dh.rms_after_fault"] = 0.2 if done else np.nan
                row[f"{p}.dalpha.rms_after_fault"] = 0.01 if done else np.nan
                row[f"{p}.k4_hat.max"], row[f"{p}.k4_hat.min"] = 1.45, 1.4
                row[f"{p}.k5_hat.max"] = 1.8 if g < 0.1 else 1.0
                row[f"{p}.k5_hat.min"] = 0.9
                row[f"{p}.de.chatter_reversals_per_s"] = 2.0 if p == "6dof" else 50.0
            rows.append(row)
    rows[-1].update(status="failed", error="boom")
    return pd.DataFrame(rows)


@pytest.mark.slow
def test_the_heat_map_is_drawn_from_a_small_table(tmp_path: Path) -> None:
    spec = _spec(
        {
            TIED: {"paths": ["law.r4", "law.r5"], "logspace": [1e-3, 10.0, 2]},
            "law.gamma": {"logspace": [0.01, 1.0, 2]},
        },  # fmt: skip
        plant="both",
        plot={"x": TIED, "y": "law.gamma", "maps": True},
    )
    df = _table(spec)
    cls = classify(df, spec, "6dof")
    assert list(cls["stable"]) == [True, True, False, False]
    assert list(cls["adaptive"]) == [True, False, False, False]  # k5 x2 at gamma 0.01
    assert list(cls["smooth"]) == [True, True, False, False]
    assert [REGIONS[i] for i in cls["region"]] == [
        "all three", "stable, smooth", "unstable", "unstable"
    ]  # fmt: skip
    linear = region_summary(df, spec, "linear")
    assert list(linear["region_name"][:2]) == ["stable, adaptive", "stable"]  # 50 reversals/s
    loose = classify(df, spec, "linear", RegionCriteria(chatter_limit=60.0, adaptive_ratio=3.0))
    assert list(loose["region"][:2]) == [3, 3]
    fig = draw_map(df, spec, "6dof")
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert len(titles) == len(DEFAULT_PANELS) and "6dof: termination" in titles[0]
    xlabels = {ax.get_xlabel() for ax in fig.axes if ax.get_xlabel()}
    assert xlabels == {f"{TIED} [1/s]"}
    paths = plot_maps(df, spec, tmp_path)
    assert [p.name for p in paths] == ["map_6dof.png", "map_linear.png"]
    assert all(p.read_bytes()[:4] == b"\x89PNG" for p in paths)
    with pytest.raises(AftcError, match="not flown"):
        draw_map(df, parse_spec({**BASE, "grid": {"law.r4": [1.0], "law.r5": [1.0]}}), "6dof")


@pytest.mark.slow
def test_a_two_by_two_subset_of_the_map_runs_and_draws(tmp_path: Path) -> None:
    import tomllib

    raw = tomllib.loads(SPEC.read_text(encoding="utf-8"))
    raw["grid"][TIED]["logspace"] = [1e-4, 20.0, 2]
    raw["grid"]["law.gamma"]["logspace"] = [1e-3, 1.0, 2]
    spec = parse_spec(raw, source=SPEC)
    t0 = time.perf_counter()
    df = run_campaign(spec, tmp_path, CampaignSettings(workers=2, progress=False))
    assert time.perf_counter() - t0 < 20.0
    assert (df["status"] == "ok").all() and len(df) == 4
    assert {"6dof.de.chatter_reversals_per_s", "linear.de.chatter_reversals_per_s"} <= set(df)
    for plant in spec.plants:
        cls = classify(df, spec, plant)
        # the slowest rates fly to the end on both plants; the paper's rates (20) do not
        assert list(cls["stable"]) == [True, True, False, False]
        assert (tmp_path / f"map_{plant}.png").is_file()
