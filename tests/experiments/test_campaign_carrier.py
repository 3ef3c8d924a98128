"""Carrier campaigns: the landing columns of the run table, the landing table per group (outcome
rates with Wilson 95 % intervals checked against scipy, counts against the run table,
dispersion), its files, a non-ship campaign without any of it, and [landing] refusals."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from campaign_specs import write_spec
from scipy.stats import binomtest

from aftc_jsb.carrier.landing import OUTCOMES
from aftc_jsb.errors import AftcError
from aftc_jsb.experiments.campaign import CampaignSettings, run_campaign
from aftc_jsb.experiments.campaign.landing import (
    SLUGS,
    LandingSettings,
    default_group,
    group_labels,
    landing_table,
    load_campaign,
    parse_campaign,
    wilson_interval,
)
from aftc_jsb.experiments.campaign.table import LANDING_FIELDS


def stuck_throttle(value: float) -> list[dict[str, Any]]:
    return [
        {
            "actuator": "dp",
            "kind": "stuck",
            "onset_s": 13.0,
            "stuck": {"kind": "constant", "value": value},
        }
    ]


PAPER = [
    {"actuator": "de", "kind": "loss", "rho": 0.5, "onset_s": 13.0},
    {"actuator": "dc", "kind": "outage", "onset_s": 13.0},
]
# 4 fault classes x 5 deck-motion phase draws (sea state 5 deck motion): traps, bolters (the
# throttle stuck high), ramp strikes and wave-offs (stuck low).
CARRIER: dict[str, Any] = {
    "name": "carrier-test",
    "base": "carrier-nominal",
    "plant": "6dof",
    "seed": 3,
    "overrides": {
        "faults": [],
        "ship.motion": {
            "pitch_amplitude_deg": [0.8202],
            "pitch_period_s": [12.0],
            "heave_amplitude_ft": [3.5638],
            "heave_period_s": [18.0],
            "seed": 0,
        },
    },
    "grid": {"faults": [[], PAPER, stuck_throttle(20.0), stuck_throttle(-20.0)]},
    "random": {"n": 5, "ship.motion.seed": {"integers": [0, 1_000_000]}},
    "landing": {"group": ["faults"]},
}
LABELS = ["nominal", "de loss 0.5 + dc outage", "dp stuck 20", "dp stuck -20"]


@pytest.fixture(scope="module")
def carrier(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, pd.DataFrame, float]:
    root = tmp_path_factory.mktemp("carrier")
    spec = write_spec(root / "carrier.toml", CARRIER)
    t0 = time.perf_counter()
    df = run_campaign(
        spec, root / "out", CampaignSettings(workers=2, progress=False, acmi_runs=["r0001"])
    )
    wall = time.perf_counter() - t0
    print(f"20-approach carrier campaign on 2 workers: {wall:.1f} s")
    return root / "out", df, wall


@pytest.mark.slow
def test_the_run_table_has_the_landing_columns_with_fixed_dtypes(
    carrier: tuple[Path, pd.DataFrame, float],
) -> None:
    out, df, _ = carrier
    assert len(df) == 20 and (df["status"] == "ok").all(), df["error"].tolist()
    cols = [c for c in df.columns if c.startswith("landing.")]
    assert cols == [f"landing.{k}" for k in LANDING_FIELDS]
    assert list(df.columns).index(cols[-1]) == len(df.columns) - 2  # before wall_s
    for key, dtype in LANDING_FIELDS.items():
        assert str(df[f"landing.{key}"].dtype) == dtype, key
    assert set(df["landing.outcome"]) <= set(OUTCOMES)
    assert len(set(df["landing.outcome"])) >= 2  # the classes differ
    traps = df[df["landing.outcome"] == "trap"]
    assert traps["landing.wire_engaged"].notna().all()
    assert traps["landing.touchdown_from_ramp_ft"].between(0.0, 300.0).all()
    back = pd.read_parquet(out / "summary.parquet")
    pd.testing.assert_frame_equal(back[cols], df[cols])


@pytest.mark.slow
def test_the_landing_table_rates_counts_and_wilson_intervals(
    carrier: tuple[Path, pd.DataFrame, float],
) -> None:
    out, df, _ = carrier
    table = pd.read_csv(out / "landing_table.csv")
    assert list(table["faults"]) == LABELS  # in grid order (the first runs are one draw)
    assert (table["runs"] == 5).all() and table["runs"].sum() == len(df)
    labels = group_labels(df, ("faults",))["faults"]
    for _, row in table.iterrows():
        runs = df[labels == row["faults"]]
        landed = int(runs["landing.outcome"].isin(OUTCOMES).sum())
        assert row["landed"] == landed == len(runs) and row["no_landing"] == 0
        rates = [row[f"{slug}.rate"] for slug in SLUGS.values()]
        assert math.isclose(sum(rates), 1.0, rel_tol=0.0, abs_tol=1e-12)
        for outcome, slug in SLUGS.items():
            k = int((runs["landing.outcome"] == outcome).sum())
            assert row[f"{slug}.count"] == k
            ci = binomtest(k, landed).proportion_ci(confidence_level=0.95, method="wilson")
            assert row[f"{slug}.ci95_low"] == pytest.approx(ci.low, abs=1e-12)
            assert row[f"{slug}.ci95_high"] == pytest.approx(ci.high, abs=1e-12)
        touched = runs[runs["landing.outcome"].isin(["trap", "bolter"])]
        assert row["touched_down"] == len(touched)
        for col in ("touchdown_from_ramp_ft", "sink_rate_fps"):
            v = touched[f"landing.{col}"].to_numpy(dtype=float)
            mean, sigma = row[f"{col}.mean"], row[f"{col}.sigma"]
            assert mean == pytest.approx(v.mean()) if v.size else np.isnan(mean)
            assert sigma == pytest.approx(v.std(ddof=1)) if v.size > 1 else np.isnan(sigma)
        hard = runs["landing.hard_landing"].dropna()
        assert row["hard_landing.count"] == int(hard.sum())
        assert row["hard_landing.evaluated"] == len(hard)
    # the same table from the run table read back (list values come back as arrays)
    again = landing_table(pd.read_parquet(out / "summary.parquet"), LandingSettings(("faults",)))
    pd.testing.assert_frame_equal(again, table, check_dtype=False)


def test_labels_two_values_share_become_their_json() -> None:
    late = [{**PAPER[0], "onset_s": 20.0}]
    df = pd.DataFrame({"faults": [[PAPER[0]], late, []]})
    labels = list(group_labels(df, ("faults",))["faults"])
    assert labels[2] == "nominal" and labels[0] != labels[1]
    assert json.loads(labels[1]) == late


@pytest.mark.slow
def test_the_landing_files_and_campaign_json(carrier: tuple[Path, pd.DataFrame, float]) -> None:
    out, df, _ = carrier
    md = (out / "landing_table.md").read_text(encoding="utf-8")
    assert md.startswith("# Landing outcomes: campaign carrier-test")
    assert "| faults | runs | landed | trap | bolter | ramp strike | wave-off |" in md
    assert md.count("\n| ") == 5  # the header and 4 groups
    assert (out / "landing_dispersion.png").stat().st_size > 20_000
    info = json.loads((out / "campaign.json").read_text(encoding="utf-8"))
    assert info["landing"]["group"] == ["faults"]


def test_wilson_interval_matches_scipy() -> None:
    for n in (1, 2, 7, 20, 113):
        for k in sorted({0, 1, n // 3, n // 2, n - 1, n}):
            ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
            low, high = wilson_interval(k, n)
            assert (low, high) == pytest.approx((ci.low, ci.high), abs=1e-12), (k, n)
    assert all(np.isnan(wilson_interval(0, 0)))
    with pytest.raises(AftcError, match="0 <= k <= n"):
        wilson_interval(3, 2)


@pytest.mark.slow
def test_a_campaign_without_a_ship_has_no_landing_columns_or_table(tmp_path: Path) -> None:
    spec = {
        "name": "no-ship",
        "base": "fault-loss",
        "plant": "linear",
        "duration_s": 2.0,
        "overrides": {"faults[0].onset_s": 1.0},
        "grid": {"faults[0].rho": [0.25, 0.75]},
    }
    path = write_spec(tmp_path / "s.toml", spec)
    df = run_campaign(
        path, tmp_path / "out", CampaignSettings(workers=1, progress=False, plot=False)
    )
    assert (df["status"] == "ok").all()
    assert not [c for c in df.columns if c.startswith("landing")]
    assert not list((tmp_path / "out").glob("landing_*"))
    assert "landing" not in json.loads((tmp_path / "out" / "campaign.json").read_text())


def test_the_default_groups_leave_out_the_seeds() -> None:
    spec, settings = parse_campaign({k: v for k, v in CARRIER.items() if k != "landing"})
    assert settings.group == default_group(spec) == ("faults",)  # random keys never group
    grid = {"ship.motion.seed": [1, 2], **CARRIER["grid"], "law.r4": [0.001, 0.01]}
    raw = {k: v for k, v in CARRIER.items() if k not in ("landing", "random")}
    spec, settings = parse_campaign({**raw, "grid": grid})
    assert settings.group == ("faults", "law.r4")
    spec, settings = parse_campaign({**raw, "landing": {"group": []}})
    assert settings.group == ()


@pytest.mark.parametrize(
    ("landing", "message"),
    [
        ({"group": ["law.kind"]}, "landing.group: 'law.kind' is not a varied parameter"),
        ({"group": "faults"}, "landing.group: expected a list of parameter names"),
        ({"group": ["faults", "faults"]}, "landing.group: a parameter is named twice"),
        ({"groups": ["faults"]}, "landing: unknown key(s) groups"),
    ],
)
def test_a_bad_landing_table_is_refused_naming_the_key(
    tmp_path: Path, landing: dict[str, Any], message: str
) -> None:
    path = write_spec(tmp_path / "bad.toml", {**CARRIER, "landing": landing})
    with pytest.raises(AftcError) as err:
        load_campaign(path)
    text = str(err.value)
    assert text.startswith(f"{path}: ") and message in text and "\n" not in text
    with pytest.raises(AftcError, match="law.kind|expected a list|named twice|unknown key"):
        run_campaign(path, tmp_path / "out", CampaignSettings(workers=1, progress=False))
    assert not (tmp_path / "out" / "summary.parquet").exists()


def test_a_landing_table_without_a_ship_or_a_bad_group_argument(tmp_path: Path) -> None:
    raw = {"base": "fault-loss", "grid": {"faults[0].rho": [0.5]}, "landing": {}}
    with pytest.raises(AftcError, match=r"^campaign: landing: the base scenario has no \[ship\]"):
        parse_campaign(raw)
    spec, _ = parse_campaign({k: v for k, v in CARRIER.items() if k != "landing"})
    with pytest.raises(AftcError, match="landing.group: 'ship.speed_kt' is not a varied"):
        run_campaign(
            spec,
            tmp_path / "out",
            CampaignSettings(landing_group=["ship.speed_kt"], progress=False),
        )


@pytest.mark.slow
def test_selected_runs_keep_their_outputs_with_an_acmi_file(
    carrier: tuple[Path, pd.DataFrame, float],
) -> None:
    out, _, _ = carrier
    kept = sorted(p.name for p in (out / "runs").iterdir())
    assert kept == ["r0001"]
    text = (out / "runs" / "r0001" / "flight.acmi").read_text()
    assert text.startswith("FileType=text/acmi/tacview") and "Type=Sea+Watercraft" in text


def test_an_unknown_acmi_run_is_refused_before_any_run(tmp_path: Path) -> None:
    spec = write_spec(tmp_path / "carrier.toml", CARRIER)
    with pytest.raises(AftcError, match="acmi runs: no run r9999 in campaign carrier-test"):
        run_campaign(
            spec, tmp_path / "out", CampaignSettings(workers=1, progress=False, acmi_runs=["r9999"])
        )
    assert not (tmp_path / "out" / "summary.parquet").exists()
