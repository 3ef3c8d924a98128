"""Run metrics on hand-made logs with known answers."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from aftc_jsb.analysis.metrics import plant_summary, settling_time


def test_settling_time_is_the_last_exit_from_the_band() -> None:
    t = np.arange(0, 10, 0.1)
    x = np.where(t < 4.0, 1.0, 0.01)
    assert settling_time(t, x, 2.0, band=0.05) == pytest.approx(2.0)  # 4.0 - onset 2.0
    assert settling_time(t, np.ones_like(t), 0.0, band=0.05) is None


def _log(n: int = 1200, dt: float = 1 / 120) -> pd.DataFrame:
    t = np.arange(n) * dt
    cols = {"t": t}
    for s in ("dv", "dalpha", "dq", "dtheta", "dh"):
        cols[f"p.x_{s}"] = np.exp(-t)
    cols["p.ucmd_de"] = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)  # chatters every frame
    cols["p.sat_de"] = np.arange(n) < n // 4
    cols["p.k4_hat"] = np.linspace(1, 2, n)
    cols["p.k5_hat"] = np.linspace(1, 3, n)
    return pd.DataFrame(cols)


def test_summary_figures() -> None:
    s = plant_summary(_log(), "p", ("de",), onset=5.0, termination="completed", dt=1 / 120)
    dv = s["states"]["dv"]
    assert dv["max_before_fault"] == pytest.approx(1.0)
    assert dv["max_after_fault"] == pytest.approx(np.exp(-5.0), rel=1e-9)
    de = s["inputs"]["de"]
    assert de["saturated_fraction"] == pytest.approx(0.25)
    assert de["total_variation_per_s"] == pytest.approx(2.0 * 1199 / 10.0, rel=1e-9)
    assert s["k5_hat"]["max"] == pytest.approx(3.0)


def test_a_run_that_hit_nan_is_never_converged() -> None:
    """Settled, then NaN (the plant stopped on a non-finite value): not converged."""
    log = _log(n=2400)
    ok = plant_summary(log, "p", ("de",), onset=5.0, termination="completed", dt=1 / 120)
    assert ok["converged"] is True
    log.loc[2000:, "p.x_dq"] = np.nan
    bad = plant_summary(log, "p", ("de",), onset=5.0, termination="non-finite", dt=1 / 120)
    assert bad["converged"] is False
    log = _log(n=2400)
    log.loc[1500, "p.ucmd_de"] = np.inf
    assert plant_summary(log, "p", ("de",), 5.0, "completed", 1 / 120)["converged"] is False


def test_a_single_run_summary_reports_the_chattering_figure() -> None:
    import tomllib

    from aftc_jsb.analysis.metrics import chatter_reversals_per_s
    from aftc_jsb.analysis.run_files import run_summary_dict
    from aftc_jsb.loop.runner import run
    from aftc_jsb.resources import scenarios_dir
    from aftc_jsb.scenario.parse import parse_scenario

    raw = tomllib.loads((scenarios_dir() / "nominal-paper-rates.toml").read_text())
    raw["duration_s"] = 3.0
    result = run(parse_scenario(raw), plant="linear")
    summary = run_summary_dict(result)
    de = summary["plants"]["linear"]["inputs"]["de"]
    u = result.log["linear.ucmd_de"].to_numpy()
    u = u[np.isfinite(result.log["linear.x_dv"].to_numpy())]
    assert de["chatter_reversals_per_s"] == chatter_reversals_per_s(u, float(result.info["dt"]))
