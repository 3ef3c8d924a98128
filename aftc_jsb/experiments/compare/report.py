"""``report.md``: one function per section, joined by :func:`build_report`.

:data:`UNMODELLED_DYNAMICS` is the one statement of what the linear reference leaves out and
so what explains the divergence that remains at small amplitude.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from aftc_jsb.experiments.compare.margins import LOOPS, LoopMargins, Margin
from aftc_jsb.experiments.compare.measures import Envelopes, rel
from aftc_jsb.experiments.compare.results import ComparedRun
from aftc_jsb.experiments.compare.variants import UNSCALED_KINDS
from aftc_jsb.learning.bundle import IDENTIFIED_FILE, JACOBIAN_FILE, ModelBundle
from aftc_jsb.plant.coords import STATE_NAMES, STATE_UNITS
from aftc_jsb.scenario.parse import Scenario

UNMODELLED_DYNAMICS = """\
What the linear reference leaves out, and so what explains the divergence that remains at
small amplitude (it does not shrink with x(0), so relative to a small response it dominates):

- **Actuator first-order lags and rate limits** (stabilator 30 rad/s and 40 deg/s, DLC
  spoilers 40 rad/s and 60 deg/s, `aircraft/cvf/cvf.xml`) and the **one-frame transport
  delay** of the JSBSim loop (a command reaches the state one frame later; the linear plant
  answers in the same frame). With the fixed LQR (R = I) they cost about 27 % on dq and 7 %
  on dtheta at any amplitude; the Jacobian model with the lags and the delay added
  (`lagged_lqr_response`) matches the 6-DOF within about 1 % (tests/experiments/test_compare.py).
  They also cut the gain margin (the table of gain margins above): the K_t learned for
  R = 0.01 I keeps a margin below 1.5 on the loop with the lags and the delay, and the
  adaptive law multiplies K_t by about eps + k4_hat^2/gamma r + k5_hat r/2 (about 2 at
  R = 0.01 I), so after such an R switch the 6-DOF oscillates into the stabilator rate limit
  while the linear plant converges.
- **Engine spool** (rate-limited N2 seek): thrust lags the throttle.
- **Descent drift of the glide-slope trim**: the trim is not an equilibrium of the
  descending aircraft (density and thrust change with altitude). `retrim = true` measures x
  and u from the local trim and removes the drift of the reference, but a law without integral
  action still trails the moving trim (about 0.08 m/s on dv after 20 s with the LQR). The
  drift baseline (the same run from x(0) = 0) measures what is left; the drift-removed table
  subtracts it.
- **Lateral-directional coupling** (the lateral SAS holds wings level; sideslip and roll are
  not in the 5-state model).
- **Alpha-dot aerodynamic terms** and other frequency-dependent effects a quasi-steady A, B
  fold in only approximately (and, for the identified model, its fit error).
"""


@dataclass(frozen=True)
class ReportInputs:
    """Everything the report shows."""

    scenario: Scenario
    path: Path
    bundle: ModelBundle
    models: Sequence[str]
    runs: Sequence[ComparedRun]
    table: pd.DataFrame
    envelopes: Envelopes
    threshold: float
    paths: Mapping[str, Path]
    out: Path
    margins: Sequence[LoopMargins] = ()

    @property
    def thr(self) -> str:
        """The threshold in percent, for headers."""
        return f"{100 * self.threshold:g} %"

    @property
    def fault_scales(self) -> list[float]:
        """Fault severity factors other than 1 in the sweep."""
        return sorted({r.fault_scale for r in self.runs if r.fault_scale not in (None, 1.0)})

    @property
    def scales(self) -> list[float]:
        """The swept x(0) scales."""
        return sorted({r.scale for r in self.runs if not r.baseline})


def build_report(inp: ReportInputs) -> str:
    """The Markdown report (plain string formatting), section by section."""
    return "".join(section(inp) for section in SECTIONS)


def _title(inp: ReportInputs) -> str:
    sc = inp.scenario
    text = f"# Linear reference against the JSBSim 6-DOF: {sc.name}\n\n"
    return text + (f"{sc.description}\n\n" if sc.description else "")


def _law_text(sc: Scenario) -> str:
    switches = ", ".join(f"{t:g} s" for t, _ in sc.law.R_switches)
    return sc.law.kind + (f"; R switches at {switches}" if switches else "")


def _faults_text(sc: Scenario) -> str:
    return (
        "; ".join(
            f"{f.actuator} {f.kind} from {f.onset_s:g} s"
            + (f" (rho {f.rho:g})" if f.rho is not None else "")
            for f in sc.faults.faults
        )
        or "none"
    )


def _setup(inp: ReportInputs) -> str:
    sc, tp, thr = inp.scenario, inp.bundle.trim_point, inp.thr
    x0 = ", ".join(f"{v:g}" for v in sc.x0)
    L = [
        "## Setup\n\n",
        f"- Scenario: `{sc.name}` ({inp.path}); {sc.duration_s:g} s; law {_law_text(sc)}; "
        f"faults: {_faults_text(sc)}; retrim = {str(sc.retrim).lower()}.\n"
        f"- x(0) = a [{x0}] ({', '.join(STATE_UNITS)}), a in "
        f"{', '.join(f'{a:g}' for a in inp.scales)}.\n"
        f"- Trim point: {tp.aircraft}, {tp.condition.speed_kt:g} kt CAS "
        f"({tp.airspeed['vt_mps']:.2f} m/s true), gamma {tp.gamma_deg:.2f} deg, "
        f"altitude {tp.condition.altitude_ft:g} ft, alpha {tp.alpha_deg:.3f} deg, "
        f"theta {tp.theta_deg:.3f} deg; frame {tp.dt:.6g} s.\n"
        f"- Model bundle: `{inp.bundle.directory}`.\n",
    ]
    for model in inp.models:
        lm = inp.bundle.linear_model(model)
        file = inp.bundle.directory / (JACOBIAN_FILE if model == "jacobian" else IDENTIFIED_FILE)
        L.append(f"- Linear model `{model}`: {lm.method} (`{file}`).\n")
    L.append(
        "- Both plants run side by side from the same x(0), with the same law settings, fault "
        "schedule and matched disturbance (runner both-plant mode).\n"
        f"- Divergence of a state: max_t |x_6dof - x_lin| / max_t |x_6dof| over the frames both "
        f"plants flew; first crossing: the first time |x_6dof(t) - x_lin(t)| / max|x_6dof| "
        f"exceeds {thr}. Drift removed: the same with x_6dof(a) - x_6dof(0) against "
        "x_lin(a) - x_lin(0), the x(0) = 0 run of the same setting subtracted.\n"
        f"- Validity envelope: the largest swept scale a such that at a and at every smaller "
        f"swept scale every state stays within {thr} (none: the smallest scale already fails; "
        "scales that pass above a failing one are listed but not in the envelope).\n"
    )
    if inp.fault_scales:
        L.append(
            "- Fault severity f: loss rho -> 1 - f (1 - rho) (an outage once f (1 - rho) >= 1); "
            "outage -> loss with rho = 1 - f for f < 1; stuck offsets (value, rate, amplitude, "
            "table values) times f; hardover, float, rate and position limits unchanged.\n"
        )
    return "".join(L)


def _envelope(inp: ReportInputs) -> str:
    env, table, thr = inp.envelopes, inp.table, inp.thr
    rows = []
    for (model, faults), value in env.raw.items():
        sub = table[(table["model"] == model) & (table["faults"] == faults) & ~table["baseline"]]
        ok = ", ".join(f"{a:g}" for a in sub.loc[sub["within"], "scale"]) or "none"
        ok_r = ", ".join(f"{a:g}" for a in sub.loc[sub["within_drift_removed"], "scale"]) or "none"
        value_r = env.drift_removed.get((model, faults))
        rows.append([model, faults, _scale_text(value), ok, _scale_text(value_r), ok_r])
    header = [
        "model",
        "faults",
        "envelope (raw)",
        f"scales within {thr} (raw)",
        "envelope (drift removed)",
        f"scales within {thr} (drift removed)",
    ]
    per_state = []
    for key in env.raw:
        for label, per in (("raw", env.per_state), ("drift removed", env.per_state_drift_removed)):
            if key in per:
                per_state.append([*key, label] + [_scale_text(per[key][s]) for s in STATE_NAMES])
    return (
        "\n## Validity envelope of the linear model\n\n"
        + _md_table(header, rows)
        + f"\nPer state, the validity envelope of that state alone ({thr}):\n\n"
        + _md_table(["model", "faults", "divergence", *STATE_NAMES], per_state)
    )


def _validity_tables(inp: ReportInputs) -> str:
    sub = inp.table[~inp.table["baseline"]]
    text = ""
    for prefix, title in (("div_", "raw"), ("divr_", "drift removed")):
        if prefix == "divr_" and not sub[[f"divr_{s}" for s in STATE_NAMES]].notna().any().any():
            continue
        worst_col = "worst_state" if prefix == "div_" else "worst_state_drift_removed"
        within_col = "within" if prefix == "div_" else "within_drift_removed"
        rows = [
            [r.model, r.faults, f"{r.scale:g}"]
            + [_pct(getattr(r, f"{prefix}{s}")) for s in STATE_NAMES]
            + [getattr(r, worst_col) or "–", "yes" if getattr(r, within_col) else "no"]
            + [r.term_6dof, r.term_linear]
            for r in sub.itertuples(index=False)
        ]
        header = ["model", "faults", "a", *STATE_NAMES, "worst", f"within {inp.thr}"]
        text += f"\n## Validity table ({title}; divergence in % of each state's 6-DOF peak)\n\n"
        text += _md_table([*header, "6-DOF", "linear"], rows)
    return text


def _gain(v: float) -> str:
    if math.isnan(v):
        return "–"
    return "inf" if math.isinf(v) else f"{v:.3g}"


def _channel_cell(m: Margin) -> str:
    pm = "" if m.phase_deg is None else f", PM {m.phase_deg:.0f} deg"
    return f"{_gain(m.upper)} ({_gain(m.lower)}{pm})"


def _margins(inp: ReportInputs) -> str:
    if not inp.margins:
        return ""
    names = list(inp.margins[0].channels)
    rows = [
        [m.model, m.weights, LOOPS[m.loop], "yes" if m.stable else "no"]
        + [_channel_cell(m.channels[n]) for n in names]
        + [f"{_gain(m.simultaneous.upper)} ({_gain(m.simultaneous.lower)})"]
        for m in inp.margins
    ]
    header = ["model", "K_t for", "loop", "stable", *names, "all inputs"]
    return (
        "\n## Gain margins at the plant input\n\n"
        "The loop broken at the plant input, u -> plant -> K_t -> u, closed by u = -K_t x. "
        "Each cell: the upper gain margin, the smallest factor k > 1 on the loop gain at which "
        "the closed loop loses stability, and in brackets the lower one (the largest such "
        "k < 1; 0: none). Per input, the other inputs stay closed "
        "(`control.stability_margins` of that loop, with its phase margin PM); all inputs: one "
        "factor on every input (where -1/k is an eigenvalue of the loop's frequency response). "
        "The adaptive law's small-signal gain is about eps + k4_hat^2/gamma r + k5_hat r/2 "
        "times K_t: compare it with the all-inputs margin of the lagged loop.\n\n"
        + _md_table(header, rows)
    )


def _figures(inp: ReportInputs) -> str:
    text = "\n## Figures\n\n"
    for model in inp.models:
        p = inp.paths.get(f"sweep_{model}")
        if p is not None:
            text += f"- Divergence against x(0) scale, {model}: ![]({rel(p, inp.out)})\n"
    return text + (
        "- Per run: trajectories of every state and input of both plants, and the running "
        "divergence per state (links in the list below).\n"
    )


def _run_row(r: ComparedRun, out: Path) -> list[str]:
    first = (
        ", ".join(f"{s} {v:.2f} s" for s, v in r.first_exceed_s.items() if v is not None) or "never"
    )
    figs = " ".join(f"[{k}]({rel(p, out)})" for k, p in r.figures.items()) or "–"
    return [
        r.key,
        r.model,
        r.faults,
        "0 (drift baseline)" if r.baseline else f"{r.scale:g}",
        r.terminations.get("6dof", ""),
        r.terminations.get("linear", ""),
        f"{r.t_both_s:.2f}",
        "–" if r.baseline else first,
        figs,
    ]


def _every_run(inp: ReportInputs) -> str:
    header = [
        "run",
        "model",
        "faults",
        "a",
        "6-DOF termination",
        "linear termination",
        "both flew [s]",
        f"first > {inp.thr} (raw)",
        "figures",
    ]
    rows = [_run_row(r, inp.out) for r in inp.runs]
    return "\n## Every run\n\n" + _md_table(header, rows)


def _left_out(inp: ReportInputs) -> str:
    text = "\n## What the linear model leaves out\n\n" + UNMODELLED_DYNAMICS
    notes = _scenario_notes(inp.scenario, bool(inp.fault_scales))
    if notes:
        text += "\nIn this scenario:\n\n" + "".join(f"- {n}\n" for n in notes)
    return text


SECTIONS: tuple[Callable[[ReportInputs], str], ...] = (
    _title,
    _setup,
    _envelope,
    _validity_tables,
    _margins,
    _figures,
    _every_run,
    _left_out,
)


def _pct(v: float | None) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if math.isinf(v):
        return "inf"
    return f"{100 * v:.1f}"


def _cell(text: Any) -> str:
    """A Markdown table cell: pipes escaped, newlines flattened."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def _md_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _scale_text(v: float | None) -> str:
    return "none" if v is None else f"{v:g}"


def _scenario_notes(sc: Scenario, fscales_used: bool) -> list[str]:
    """What in this scenario forces or changes the comparison, beyond x(0)."""
    notes = []
    if sc.law.R_switches:
        sw = ", ".join(f"t = {t:g} s" for t, _ in sc.law.R_switches)
        gain = "re-learned" if sc.law.relearn_on_switch else "kept"
        notes.append(
            f"The law switches R at {sw} (K_t {gain}): a higher-gain loop whose margin against "
            "the unmodelled actuator lags and loop delay is small on the 6-DOF; expect the "
            "plants to part at the switch at any scale."
        )
    if sc.disturbance.active:
        g0 = sc.disturbance.evaluate(0.0, np.zeros(len(STATE_NAMES)), np.zeros(len(sc.input_names)))
        if np.any(np.abs(g0) > 0):
            vals = ", ".join(f"{n} {v:+.3g}" for n, v in zip(sc.input_names, g0, strict=True))
            notes.append(
                f"The matched disturbance is nonzero at x = 0 (G(0) + F w(0) = {vals}): a "
                "forcing that does not scale with x(0), so at small scales it dominates both "
                "plants' responses (the drift baseline contains it)."
            )
    if not sc.retrim:
        notes.append(
            "x and u are measured from the fixed glide-slope trim (retrim = false): the descent "
            "drift is in the 6-DOF's response and not in the linear plant's."
        )
    if fscales_used and any(f.kind in UNSCALED_KINDS for f in sc.faults.faults):
        notes.append(
            "Faults of kinds "
            + ", ".join(sorted({f.kind for f in sc.faults.faults if f.kind in UNSCALED_KINDS}))
            + " are not scaled by the fault severity factor."
        )
    return notes
