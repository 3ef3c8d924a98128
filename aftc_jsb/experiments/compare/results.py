"""What a comparison hands back: one record per both-plant run, and the whole result."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from aftc_jsb.experiments.compare.margins import LoopMargins


@dataclass(frozen=True)
class ComparedRun:
    """One both-plant run of the sweep and its divergence figures of merit."""

    key: str
    model: str
    faults: str
    fault_scale: float | None
    scale: float
    baseline: bool
    terminations: dict[str, str]
    t_both_s: float
    divergence: dict[str, float]
    first_exceed_s: dict[str, float | None]
    divergence_drift_removed: dict[str, float] | None
    first_exceed_drift_removed_s: dict[str, float | None] | None
    figures: dict[str, Path]
    log: pd.DataFrame = field(repr=False, compare=False)


@dataclass(frozen=True)
class ComparisonResult:
    """The validity table, the validity envelopes, the loop margins and every path written."""

    scenario: str
    threshold: float
    table: pd.DataFrame
    envelopes: dict[tuple[str, str], float | None]
    envelopes_drift_removed: dict[tuple[str, str], float | None]
    state_envelopes: dict[tuple[str, str], dict[str, float | None]]
    state_envelopes_drift_removed: dict[tuple[str, str], dict[str, float | None]]
    runs: tuple[ComparedRun, ...]
    paths: dict[str, Path]
    margins: tuple[LoopMargins, ...] = ()
