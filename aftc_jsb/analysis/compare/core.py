"""Where the linear design stops telling the truth: the linear reference against the 6-DOF.

:func:`compare` sweeps the amplitude of x(0) (``x0 -> a x0``) for one scenario, runs the
JSBSim 6-DOF and the linear reference side by side (the runner's both-plant mode) with the
scenario's faults, optionally without them and with their severity scaled, and measures per
state the relative divergence ``max_t |x_6dof - x_lin| / max_t |x_6dof|`` over the time both
plants flew, and the first time the running divergence ``|x_6dof(t) - x_lin(t)| / max|x_6dof|``
exceeds the threshold (10 %). Across scales it builds a validity table (CSV, Parquet, and a
Markdown table in ``report.md``), a log-log plot of divergence against the x(0) scale and the
linear model's validity envelope: the largest swept scale a such that at a and at every
smaller swept scale every state stays within the threshold.

A drift baseline (the same run from x(0) = 0) is run for every model and fault setting: the
6-DOF does not stay at x = 0 from x(0) = 0 (see below), the linear plant does (unless a
disturbance or stuck fault forces it). The "drift-removed" columns compare the responses to
x(0) alone, ``x_6dof(a) - x_6dof(0)`` against ``x_lin(a) - x_lin(0)``.

Fault severity scaling by a factor ``f`` (``fault_scales``), per fault kind:

- ``loss``: the lost fraction scales, ``rho -> 1 - f (1 - rho)``; at ``f (1 - rho) >= 1`` the
  fault becomes an outage;
- ``outage`` (lost fraction 1): ``f < 1`` makes it a loss with ``rho = 1 - f``; ``f >= 1``
  leaves it an outage;
- ``stuck``: the actuator stays stuck (rho = 0, sigma = 1); its stuck offset from trim scales
  (``value``, ``rate``, ``amplitude`` and table ``values`` times ``f``);
- ``hardover``, ``float``, ``rate_limit``, ``position_limit``: unchanged (a malfunction or a
  limit has no severity factor here).

Unmodelled dynamics that explain the divergence that remains at small amplitude (it does not
shrink with the amplitude, so relative to a small response it dominates):

- actuator first-order lags (stabilator 30 rad/s, DLC spoilers 40 rad/s) and rate limits
  (40 and 60 deg/s) of ``aircraft/cvf/cvf.xml``, and the one-frame transport delay of the
  JSBSim loop (a command written before ``run()`` reaches the state one frame later): the
  linear plant answers a stabilator command within the same frame. With the fixed LQR
  (R = I) this costs about 27 % on dq (whose peak is the initial stabilator kick) and 7 % on
  dtheta at any amplitude; adding the lags and the delay to the Jacobian model
  (:func:`lagged_lqr_response`) brings every state within about 1 %. The lags and the delay
  also cut the gain margin: the gain learned for R = 0.01 I has a margin below 1.5 on the
  6-DOF, and the adaptive law's small-signal gain is about ``eps + k4_hat^2 / gamma * r +
  k5_hat r / 2`` times it (about 2 for R = 0.01 I), so after such an R switch the 6-DOF
  oscillates into the stabilator rate limit while the linear plant converges;
- engine spool (rate-limited N2 seek): thrust lags the throttle;
- the descent drift of the glide-slope trim: the trim is not an equilibrium of the
  descending aircraft (density and thrust change with altitude). ``retrim = true`` measures x
  and u from the local trim and removes the drift of the reference, but a law without
  integral action still trails the moving trim (about 0.08 m/s on dv after 20 s with the LQR);
  the drift baseline measures what is left;
- lateral-directional coupling (the lateral SAS holds wings level; sideslip and roll
  excursions are not in the 5-state model);
- alpha-dot aerodynamic terms and the other frequency-dependent effects a quasi-steady
  5-state A and B fold in only approximately (and the identified model's fit error).
"""

from __future__ import annotations

import copy
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.ticker import NullFormatter  # noqa: E402

from aftc_jsb.analysis.figures import STYLE  # noqa: E402
from aftc_jsb.atomic import write_atomic, write_json_atomic, write_text_atomic  # noqa: E402
from aftc_jsb.errors import AftcError  # noqa: E402
from aftc_jsb.learning.bundle import IDENTIFIED_FILE, JACOBIAN_FILE, ModelBundle  # noqa: E402
from aftc_jsb.loop.runner import RunResult, run  # noqa: E402
from aftc_jsb.plant.coords import STATE_LABELS, STATE_NAMES, STATE_UNITS  # noqa: E402
from aftc_jsb.plant.linear_plant import discretize  # noqa: E402
from aftc_jsb.plant.linearize import LinearModel  # noqa: E402
from aftc_jsb.plant.sim import load_profile  # noqa: E402
from aftc_jsb.scenario.parse import Scenario, parse_scenario, resolve_path  # noqa: E402

DEFAULT_SCALES: tuple[float, ...] = (0.25, 0.5, 1.0, 2.0, 4.0)
THRESHOLD = 0.10
MODEL_NAMES = ("identified", "jacobian")
NO_FAULTS = "no faults"
# cvf actuators (aircraft/cvf/cvf.xml): first-order lags in rad/s (inf: none modelled).
ACTUATOR_LAGS: dict[str, float] = {"de": 30.0, "dc": 40.0, "dp": math.inf}
UNSCALED_KINDS = ("hardover", "float", "rate_limit", "position_limit")

UNMODELLED_DYNAMICS = """\
What the linear reference leaves out, and so what explains the divergence that remains at
small amplitude (it does not shrink with x(0), so relative to a small response it dominates):

- **Actuator first-order lags and rate limits** (stabilator 30 rad/s and 40 deg/s, DLC
  spoilers 40 rad/s and 60 deg/s) and the **one-frame transport delay** of the JSBSim loop
  (a command reaches the state one frame later; the linear plant answers in the same frame).
  With the fixed LQR (R = I) they cost about 27 % on dq and 7 % on dtheta at any amplitude;
  the Jacobian model with the lags and the delay added matches the 6-DOF within about 1 %
  (tests/test_compare.py). They also cut the gain margin: the K_t learned for R = 0.01 I
  keeps a margin below 1.5 on the 6-DOF and the adaptive law multiplies it by about
  eps + k4_hat^2/gamma r + k5_hat r/2 (about 2 at R = 0.01 I), so after such an R switch the
  6-DOF oscillates into the stabilator rate limit while the linear plant converges.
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
    """The validity table, the validity envelopes and every path written."""

    scenario: str
    threshold: float
    table: pd.DataFrame
    envelopes: dict[tuple[str, str], float | None]
    envelopes_drift_removed: dict[tuple[str, str], float | None]
    state_envelopes: dict[tuple[str, str], dict[str, float | None]]
    state_envelopes_drift_removed: dict[tuple[str, str], dict[str, float | None]]
    runs: tuple[ComparedRun, ...]
    paths: dict[str, Path]


# --------------------------------------------------------------------------- validation


def _positive_numbers(values: Any, what: str) -> tuple[float, ...]:
    """A non-empty, repeat-free, ascending tuple of finite positive numbers, else AftcError."""
    if isinstance(values, str | bytes) or not isinstance(values, Sequence | np.ndarray):
        raise AftcError(f"{what}: expected a list of positive numbers, got {values!r}")
    if len(values) == 0:
        raise AftcError(f"{what}: empty (give at least one positive number)")
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int | float | np.integer | np.floating):
            raise AftcError(f"{what}: expected numbers, got {v!r}")
        v = float(v)
        if not math.isfinite(v) or v <= 0:
            raise AftcError(f"{what}: every value must be finite and > 0, got {v:g}")
        out.append(v)
    if len(set(out)) != len(out):
        raise AftcError(f"{what}: repeated value in {out}")
    return tuple(sorted(out))


def _models(plant_models: str | Sequence[str]) -> tuple[str, ...]:
    names = [plant_models] if isinstance(plant_models, str) else list(plant_models)
    if names == ["both"]:
        names = list(MODEL_NAMES)
    bad = [n for n in names if n not in MODEL_NAMES]
    if not names or bad:
        raise AftcError(
            f"plant_models must be 'identified', 'jacobian', 'both' or a list of them, "
            f"got {plant_models!r}"
        )
    return tuple(dict.fromkeys(names))


def _load_raw(scenario: str | Path) -> tuple[dict[str, Any], Path]:
    path = resolve_path(scenario)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8")), path
    except tomllib.TOMLDecodeError as exc:
        raise AftcError(f"{path}: not valid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise AftcError(f"{path}: cannot read: {exc}") from None


def _apply_overrides(raw: dict[str, Any], overrides: Mapping[str, Any] | None) -> dict[str, Any]:
    """Top-level keys replace; a table given as a dict is merged into the file's table."""
    raw = copy.deepcopy(raw)
    if overrides is None:
        return raw
    if not isinstance(overrides, Mapping):
        raise AftcError(f"overrides: expected a mapping of scenario keys, got {overrides!r}")
    for key, value in overrides.items():
        if isinstance(value, Mapping) and isinstance(raw.get(key), dict):
            raw[key] = {**raw[key], **copy.deepcopy(dict(value))}
        else:
            raw[key] = copy.deepcopy(value)
    return raw


def _parse(raw: dict[str, Any], path: Path) -> Scenario:
    try:
        return parse_scenario(raw, source=str(path), default_name=path.stem)
    except AftcError as exc:
        raise AftcError(f"{path}: {exc}") from None


# --------------------------------------------------------------------------- variants


def scale_fault(raw_fault: Mapping[str, Any], f: float) -> dict[str, Any]:
    """A copy of one ``[[faults]]`` table with its severity scaled by ``f`` (module docstring).

    Tables that are not a well-formed loss, outage or stuck fault come back unchanged (the
    scenario parser reports what is wrong with them).
    """
    fault = copy.deepcopy(dict(raw_fault))
    try:
        return _scaled(fault, float(f))
    except (TypeError, ValueError):
        return copy.deepcopy(dict(raw_fault))


def _scaled(fault: dict[str, Any], f: float) -> dict[str, Any]:
    kind = fault.get("kind")
    if kind == "loss":
        lost = f * (1.0 - float(fault.get("rho", 1.0)))
        if lost >= 1.0:
            fault["kind"] = "outage"
            fault.pop("rho", None)
        else:
            fault["rho"] = 1.0 - lost
    elif kind == "outage" and f < 1.0:
        fault["kind"] = "loss"
        fault["rho"] = 1.0 - f
        fault.pop("sigma", None)
    elif kind == "stuck" and isinstance(fault.get("stuck"), Mapping):
        stuck = dict(fault["stuck"])
        for name in ("value", "rate", "amplitude"):
            if name in stuck:
                stuck[name] = f * float(stuck[name])
        if "values" in stuck:
            stuck["values"] = [f * float(v) for v in stuck["values"]]
        fault["stuck"] = stuck
    return fault


def _variant(
    raw: dict[str, Any],
    path: Path,
    x0: tuple[float, ...],
    scale: float,
    fault_scale: float | None,
    model: str,
) -> Scenario:
    """The scenario with x0 -> scale x0, faults scaled (None: removed), and the linear model."""
    v = copy.deepcopy(raw)
    v.setdefault("initial", {})
    v["initial"]["x0"] = [scale * c for c in x0]
    v.setdefault("aircraft", {})
    v["aircraft"]["linear_model"] = model
    if fault_scale is None:
        v.pop("faults", None)
    elif fault_scale != 1.0:
        v["faults"] = [scale_fault(f, fault_scale) for f in v.get("faults", [])]
    return _parse(v, path)


def _fault_label(fault_scale: float | None) -> str:
    return NO_FAULTS if fault_scale is None else f"faults x{fault_scale:g}"


def _run_key(model: str, fault_scale: float | None, scale: float) -> str:
    faults = "nofaults" if fault_scale is None else f"faults{fault_scale:g}"
    return f"{model}_{faults}_x0-{scale:g}"


# --------------------------------------------------------------------------- measures


def _states(log: pd.DataFrame, plant: str) -> np.ndarray:
    return np.stack([log[f"{plant}.x_{s}"].to_numpy(float) for s in STATE_NAMES], axis=1)


def divergence(
    x6: np.ndarray, xl: np.ndarray, t: np.ndarray, threshold: float = THRESHOLD
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per state ``max|x6 - xl| / max|x6|``, first time the running ratio exceeds ``threshold``.

    ``x6``, ``xl``: (frames, n) on the frames both plants flew. Returns (ratio (n,), first
    crossing time (n,), NaN if never; running ratio (frames, n)). A state whose 6-DOF peak is
    0 gets ratio 0 if the plants agree exactly, else inf.
    """
    peak = np.max(np.abs(x6), axis=0) if len(x6) else np.zeros(x6.shape[1])
    err = np.abs(x6 - xl)
    running = err / np.where(peak > 0, peak, 1.0)
    running = np.where(peak > 0, running, np.where(err > 0, np.inf, 0.0))
    ratio = running.max(axis=0) if len(x6) else np.full(x6.shape[1], np.nan)
    first = np.full(x6.shape[1], np.nan)
    for i in range(x6.shape[1]):
        above = np.nonzero(running[:, i] > threshold)[0]
        if above.size:
            first[i] = t[above[0]]
    return ratio, first, running


def _both_flew(log: pd.DataFrame) -> np.ndarray:
    return np.isfinite(_states(log, "6dof")).all(1) & np.isfinite(_states(log, "linear")).all(1)


def _measure(log: pd.DataFrame, base: pd.DataFrame | None, threshold: float) -> dict[str, Any]:
    """Raw and drift-removed divergence of one run (``base``: the x(0) = 0 run or None)."""
    t = log["t"].to_numpy(float)
    ok = _both_flew(log)
    x6, xl = _states(log, "6dof"), _states(log, "linear")
    ratio, first, running = divergence(x6[ok], xl[ok], t[ok], threshold)
    out: dict[str, Any] = {
        "ratio": ratio,
        "first": first,
        "t": t[ok],
        "running": running,
        "t_both_s": float(ok.sum() * (t[1] - t[0])) if len(t) > 1 else 0.0,
    }
    out["ratio_r"] = out["first_r"] = out["running_r"] = out["t_r"] = None
    if base is not None:
        k = min(len(log), len(base))
        okr = ok[:k] & _both_flew(base)[:k]
        d6 = x6[:k] - _states(base, "6dof")[:k]
        dl = xl[:k] - _states(base, "linear")[:k]
        r, f, run_r = divergence(d6[okr], dl[okr], t[:k][okr], threshold)
        out.update(ratio_r=r, first_r=f, running_r=run_r, t_r=t[:k][okr])
    return out


def _as_dict(values: np.ndarray | None) -> dict[str, float] | None:
    return None if values is None else dict(zip(STATE_NAMES, map(float, values), strict=True))


def _times(values: np.ndarray | None) -> dict[str, float | None] | None:
    if values is None:
        return None
    return {
        s: (float(v) if math.isfinite(v) else None)
        for s, v in zip(STATE_NAMES, values, strict=True)
    }


def _worst(ratio: Mapping[str, float] | None) -> tuple[str | None, float]:
    if not ratio:
        return None, math.nan
    finite = {k: v for k, v in ratio.items() if not math.isnan(v)}
    if not finite:
        return None, math.nan
    name = max(finite, key=lambda k: finite[k])
    return name, finite[name]


def _within(ratio: Mapping[str, float] | None, threshold: float) -> bool:
    return bool(ratio) and all(v <= threshold for v in ratio.values())  # NaN compares False


def lagged_lqr_response(
    model: LinearModel,
    K: np.ndarray,
    x0: Sequence[float],
    dt: float,
    frames: int,
    lags: Mapping[str, float] | None = None,
    delay_frames: int = 1,
) -> np.ndarray:
    """The linear model under ``u = -K x`` with first-order actuator lags and a transport delay.

    ``lags`` maps input names to lag break frequencies in rad/s (inf or missing: no lag;
    default :data:`ACTUATOR_LAGS`); ``delay_frames`` frames pass between reading x and the
    command reaching the actuators (1 for the JSBSim loop). Returns x for ``frames`` frames
    (frames, n), starting at ``x0``. The explanation tool for the small-amplitude residual.
    """
    lags = ACTUATOR_LAGS if lags is None else lags
    A, B = model.a, model.b
    n, m = B.shape
    if delay_frames < 0 or frames < 1:
        raise AftcError("lagged_lqr_response: delay_frames must be >= 0 and frames >= 1")
    lagged = [
        j for j, name in enumerate(model.input_names) if math.isfinite(lags.get(name, math.inf))
    ]
    rates = np.array([lags[model.input_names[j]] for j in lagged])
    na = len(lagged)
    Ac = np.zeros((n + na, n + na))
    Bc = np.zeros((n + na, m))
    Ac[:n, :n] = A
    for i, j in enumerate(lagged):
        Ac[:n, n + i] = B[:, j]
        Ac[n + i, n + i] = -rates[i]
        Bc[n + i, j] = rates[i]
    for j in set(range(m)) - set(lagged):
        Bc[:n, j] = B[:, j]
    disc = discretize(Ac, Bc, dt)
    z = np.zeros(n + na)
    z[:n] = np.asarray(x0, dtype=float)
    pending = [np.zeros(m) for _ in range(delay_frames)]
    X = np.empty((frames, n))
    for k in range(frames):
        X[k] = z[:n]
        pending.append(-K @ z[:n])
        z = disc.Phi @ z + disc.Gamma @ pending.pop(0)
    return X


# --------------------------------------------------------------------------- figures


def _save(fig: Any, path: Path) -> Path:
    write_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=100))
    plt.close(fig)
    return path


def _events(sc: Scenario) -> list[float]:
    return sorted({*sc.faults.onsets(), *(t for t, _ in sc.law.R_switches)})


def figure_trajectories(result: RunResult, title: str, path: Path) -> Path:
    """Every state (paper order and units) and input of both plants, overlaid."""
    sc, log = result.scenario, result.log
    inputs = load_profile(sc.aircraft).inputs
    rows = len(STATE_NAMES) + len(inputs)
    fig, axes = plt.subplots(rows, 1, figsize=(8.5, 1.55 * rows + 1), sharex=True)
    t = log["t"]
    for ax, name, unit, label in zip(axes, STATE_NAMES, STATE_UNITS, STATE_LABELS, strict=False):
        for p in result.plants:
            ax.plot(t, log[f"{p}.x_{name}"], lw=1.0, **STYLE[p])
        ax.set_ylabel(f"{name} [{unit}]", fontsize=8)
        ax.set_title(label, fontsize=7, loc="left")
    for ax, ch in zip(axes[len(STATE_NAMES) :], inputs, strict=True):
        for p in result.plants:
            ax.plot(t, log[f"{p}.ucmd_{ch.name}"], lw=0.9, **STYLE[p])
            applied = {**STYLE[p], "label": STYLE[p]["label"] + " applied", "linestyle": ":"}
            ax.plot(t, log[f"{p}.u_{ch.name}"], lw=0.8, alpha=0.7, **applied)
        ax.set_ylabel(f"{ch.name} [{ch.unit}]", fontsize=8)
        ax.set_title(f"{ch.label} (command; dotted: applied)", fontsize=7, loc="left")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
        for ev in _events(sc):
            ax.axvline(ev, color="0.5", lw=0.8, ls=":")
    axes[0].legend(loc="best", fontsize=7)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title, fontsize=9)
    fig.subplots_adjust(left=0.1, right=0.97, top=0.94, bottom=0.05, hspace=0.45)
    return _save(fig, path)


def figure_divergence(measure: Mapping[str, Any], threshold: float, title: str, path: Path) -> Path:
    """Running divergence per state, the threshold and its first crossing."""
    fig, axes = plt.subplots(len(STATE_NAMES), 1, figsize=(8.5, 9), sharex=True)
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
        ax.set_ylabel(f"{name}", fontsize=8)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
        ax.legend(loc="lower right", fontsize=7)
    axes[0].set_title(
        f"|x_6dof - x_lin| / max|x_6dof| per state; red: {100 * threshold:g} % and first crossing",
        fontsize=8,
    )
    axes[-1].set_xlabel("t [s] (frames both plants flew)")
    fig.suptitle(title, fontsize=9)
    fig.subplots_adjust(left=0.1, right=0.97, top=0.92, bottom=0.05, hspace=0.45)
    return _save(fig, path)


def figure_scale_sweep(
    table: pd.DataFrame, model: str, threshold: float, title: str, path: Path
) -> Path:
    """Divergence against the x(0) scale (log-log), one panel per fault setting."""
    sub = table[(table["model"] == model) & ~table["baseline"]]
    settings = list(dict.fromkeys(sub["faults"]))
    prefixes = [("div_", "raw")]
    if sub[[f"divr_{s}" for s in STATE_NAMES]].notna().any().any():
        prefixes.append(("divr_", "drift removed"))
    fig, axes = plt.subplots(
        len(prefixes),
        len(settings),
        figsize=(4.8 * len(settings), 3.8 * len(prefixes)),
        squeeze=False,
    )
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
            ax.set_ylabel("max|x6 - xl| / max|x6|")
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


# --------------------------------------------------------------------------- the sweep


def compare(
    scenario_name_or_path: str | Path,
    scales: Sequence[float] = DEFAULT_SCALES,
    fault_scales: Sequence[float] | None = None,
    out: str | Path | None = None,
    plant_models: str | Sequence[str] = "identified",
    with_and_without_faults: bool = True,
    *,
    overrides: Mapping[str, Any] | None = None,
    drift_baseline: bool = True,
    threshold: float = THRESHOLD,
    figures: bool = True,
    bundle: ModelBundle | None = None,
) -> ComparisonResult:
    """Sweep x(0) amplitude (and fault severity), run both plants, write the validity report.

    ``scales``: factors a for ``x0 -> a x0``; ``fault_scales``: severity factors (module
    docstring; None: the scenario's faults as they are); ``out``: output folder (default
    ``compare-<scenario>``); ``plant_models``: 'identified', 'jacobian', 'both' or a list;
    ``with_and_without_faults``: also run with the faults removed; ``overrides``: raw scenario
    keys patched in before parsing (tables given as dicts are merged, e.g. ``{"duration_s":
    20.0, "law": {"kind": "lqr"}}``); ``drift_baseline``: also run from x(0) = 0 for the
    drift-removed columns. Writes ``report.md``, ``validity.csv``, ``validity.parquet``,
    ``envelopes.json`` and the figures into ``out``.

    Residual divergence at small amplitude comes from what the linear plant leaves out:
    actuator lags (stabilator 30 rad/s, DLC 40 rad/s), rate limits and the one-frame loop
    delay, engine spool, the descent drift of the glide-slope trim (``retrim = true`` removes
    the reference's drift; a law without integral action still trails it), lateral coupling
    and alpha-dot terms (see the module docstring).
    """
    scales = _positive_numbers(scales, "scales")
    fscales = None if fault_scales is None else _positive_numbers(fault_scales, "fault_scales")
    models = _models(plant_models)
    if isinstance(threshold, bool) or not (
        isinstance(threshold, int | float) and math.isfinite(threshold) and threshold > 0
    ):
        raise AftcError(f"threshold must be a finite number > 0, got {threshold!r}")
    raw_file, path = _load_raw(scenario_name_or_path)
    raw = _apply_overrides(raw_file, overrides)
    base_sc = _parse(raw, path)
    if not any(base_sc.x0):
        raise AftcError(f"{path}: x(0) is zero, there is nothing to scale")
    has_faults = bool(base_sc.faults.faults)
    if fscales is not None and not has_faults:
        raise AftcError(f"fault_scales given but scenario {base_sc.name} has no faults")
    settings: list[float | None] = list(fscales or (1.0,)) if has_faults else []
    if with_and_without_faults or not has_faults:
        settings.append(None)
    out = Path(out) if out is not None else Path(f"compare-{base_sc.name}")
    bundle = bundle or ModelBundle.open(base_sc.models_dir())
    for model in models:
        bundle.linear_model(model)  # fail before any run if a model file is missing

    runs: list[ComparedRun] = []
    for model in models:
        for fs in settings:
            base_log = None
            if drift_baseline:
                res0 = run(_variant(raw, path, base_sc.x0, 0.0, fs, model), bundle=bundle)
                base_log = res0.log
                runs.append(
                    _record(res0, None, model, fs, 0.0, True, threshold, out, figures, base_sc)
                )
            for a in scales:
                res = run(_variant(raw, path, base_sc.x0, a, fs, model), bundle=bundle)
                runs.append(
                    _record(res, base_log, model, fs, a, False, threshold, out, figures, base_sc)
                )
    table = _table(runs, out, threshold)
    env = _envelopes(table, models, settings, "within")
    env_r = _envelopes(table, models, settings, "within_drift_removed") if drift_baseline else {}
    st_env = _state_envelopes(table, models, settings, "div_", threshold)
    st_env_r = (
        _state_envelopes(table, models, settings, "divr_", threshold) if drift_baseline else {}
    )
    paths: dict[str, Path] = {}
    csv_table = table.copy()
    paths["csv"] = write_atomic(
        out / "validity.csv", lambda tmp: csv_table.to_csv(tmp, index=False, float_format="%.6g")
    )
    paths["parquet"] = write_atomic(
        out / "validity.parquet", lambda tmp: csv_table.to_parquet(tmp, index=False)
    )
    if figures:
        for model in models:
            paths[f"sweep_{model}"] = figure_scale_sweep(
                table,
                model,
                threshold,
                f"{base_sc.name}: linear ({model}) vs 6-DOF divergence against x(0) scale",
                out / f"divergence_vs_scale_{model}.png",
            )
    paths["envelopes"] = write_json_atomic(
        out / "envelopes.json",
        _envelopes_json(base_sc, threshold, env, env_r, st_env, st_env_r, scales),
    )
    report = _report(
        base_sc,
        path,
        bundle,
        models,
        runs,
        table,
        (env, env_r, st_env, st_env_r),
        threshold,
        paths,
        out,
    )
    paths["report"] = write_text_atomic(out / "report.md", report)
    return ComparisonResult(
        scenario=base_sc.name,
        threshold=threshold,
        table=table,
        envelopes=env,
        envelopes_drift_removed=env_r,
        state_envelopes=st_env,
        state_envelopes_drift_removed=st_env_r,
        runs=tuple(runs),
        paths=paths,
    )


def _record(
    res: RunResult,
    base_log: pd.DataFrame | None,
    model: str,
    fs: float | None,
    scale: float,
    baseline: bool,
    threshold: float,
    out: Path,
    figures: bool,
    base_sc: Scenario,
) -> ComparedRun:
    key = _run_key(model, fs, scale)
    m = _measure(res.log, base_log, threshold)
    figs: dict[str, Path] = {}
    if figures:
        what = "drift baseline, x(0) = 0" if baseline else f"x(0) x {scale:g}"
        title = f"{base_sc.name}: {what}, {_fault_label(fs)}, linear model {model}"
        figs["trajectories"] = figure_trajectories(res, title, out / "runs" / key / "traj.png")
        if not baseline:
            figs["divergence"] = figure_divergence(
                m, threshold, title, out / "runs" / key / "divergence.png"
            )
    return ComparedRun(
        key=key,
        model=model,
        faults=_fault_label(fs),
        fault_scale=fs,
        scale=scale,
        baseline=baseline,
        terminations=dict(res.terminations),
        t_both_s=m["t_both_s"],
        divergence=_as_dict(m["ratio"]) or {},
        first_exceed_s=_times(m["first"]) or {},
        divergence_drift_removed=None if baseline else _as_dict(m["ratio_r"]),
        first_exceed_drift_removed_s=None if baseline else _times(m["first_r"]),
        figures=figs,
        log=res.log,
    )


def _table(runs: Sequence[ComparedRun], out: Path, threshold: float) -> pd.DataFrame:
    """One row per run (drift baselines flagged), the columns of validity.csv."""
    rows = []
    for r in runs:
        worst, worst_v = _worst(r.divergence)
        worst_r, worst_rv = _worst(r.divergence_drift_removed)
        row: dict[str, Any] = {
            "model": r.model,
            "faults": r.faults,
            "fault_scale": math.nan if r.fault_scale is None else r.fault_scale,
            "scale": r.scale,
            "baseline": r.baseline,
        }
        for s in STATE_NAMES:
            row[f"div_{s}"] = r.divergence.get(s, math.nan)
        for s in STATE_NAMES:
            v = r.first_exceed_s.get(s)
            row[f"t_exceed_{s}"] = math.nan if v is None else v
        row.update(worst_state=worst or "", worst_divergence=worst_v)
        row["within"] = (not r.baseline) and _within(r.divergence, threshold)
        dr = r.divergence_drift_removed or {}
        for s in STATE_NAMES:
            row[f"divr_{s}"] = dr.get(s, math.nan)
        for s in STATE_NAMES:
            v = (r.first_exceed_drift_removed_s or {}).get(s)
            row[f"t_exceedr_{s}"] = math.nan if v is None else v
        row.update(worst_state_drift_removed=worst_r or "", worst_drift_removed=worst_rv)
        row["within_drift_removed"] = (not r.baseline) and _within(dr, threshold)
        row.update(
            term_6dof=r.terminations.get("6dof", ""),
            term_linear=r.terminations.get("linear", ""),
            t_both_s=r.t_both_s,
            trajectories=_rel(r.figures.get("trajectories"), out),
            divergence_figure=_rel(r.figures.get("divergence"), out),
        )
        rows.append(row)
    return pd.DataFrame(rows)


def _rel(p: Path | None, out: Path) -> str:
    if p is None:
        return ""
    try:
        return p.relative_to(out).as_posix()
    except ValueError:
        return p.as_posix()


def validity_envelope(scales: Sequence[float], within: Sequence[bool]) -> float | None:
    """The largest scale a such that every swept scale <= a passes (None: the smallest fails).

    Scales that pass above a failing one are not in the envelope (the report lists them).
    """
    best = None
    for a, ok in sorted(zip(scales, within, strict=True)):
        if not ok:
            break
        best = float(a)
    return best


def _setting_rows(table: pd.DataFrame, model: str, label: str) -> pd.DataFrame:
    sel = (table["model"] == model) & (table["faults"] == label) & ~table["baseline"]
    return table[sel].sort_values("scale")


def _envelopes(
    table: pd.DataFrame, models: Sequence[str], settings: Sequence[float | None], column: str
) -> dict[tuple[str, str], float | None]:
    """Validity envelope (every state within the threshold) per (model, fault setting)."""
    env: dict[tuple[str, str], float | None] = {}
    for model in models:
        for fs in settings:
            rows = _setting_rows(table, model, _fault_label(fs))
            env[(model, _fault_label(fs))] = validity_envelope(rows["scale"], rows[column])
    return env


def _state_envelopes(
    table: pd.DataFrame,
    models: Sequence[str],
    settings: Sequence[float | None],
    prefix: str,
    threshold: float,
) -> dict[tuple[str, str], dict[str, float | None]]:
    """Per state: the validity envelope of that state alone."""
    env: dict[tuple[str, str], dict[str, float | None]] = {}
    for model in models:
        for fs in settings:
            rows = _setting_rows(table, model, _fault_label(fs))
            env[(model, _fault_label(fs))] = {
                s: validity_envelope(
                    rows["scale"], rows[f"{prefix}{s}"].to_numpy(float) <= threshold
                )
                for s in STATE_NAMES
            }
    return env


def _envelopes_json(
    sc: Scenario,
    threshold: float,
    env: Mapping[tuple[str, str], float | None],
    env_r: Mapping[tuple[str, str], float | None],
    st_env: Mapping[tuple[str, str], Mapping[str, float | None]],
    st_env_r: Mapping[tuple[str, str], Mapping[str, float | None]],
    scales: Sequence[float],
) -> dict[str, Any]:
    return {
        "scenario": sc.name,
        "threshold": threshold,
        "scales": list(scales),
        "definition": (
            "largest swept x(0) scale a such that at a and at every smaller swept scale "
            "max_t|x_6dof - x_lin| / max_t|x_6dof| <= threshold on every state (null: the "
            "smallest swept scale already fails)"
        ),
        "envelopes": [
            {
                "model": model,
                "faults": faults,
                "raw": value,
                "drift_removed": env_r.get((model, faults)),
                "per_state_raw": dict(st_env.get((model, faults), {})),
                "per_state_drift_removed": dict(st_env_r.get((model, faults), {})),
            }
            for (model, faults), value in env.items()
        ],
    }


# --------------------------------------------------------------------------- report.md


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


def _report(
    sc: Scenario,
    path: Path,
    bundle: ModelBundle,
    models: Sequence[str],
    runs: Sequence[ComparedRun],
    table: pd.DataFrame,
    envelopes: tuple[Mapping, Mapping, Mapping, Mapping],
    threshold: float,
    paths: Mapping[str, Path],
    out: Path,
) -> str:
    """The Markdown report (plain string formatting)."""
    env, env_r, st_env, st_env_r = envelopes
    tp = bundle.trim_point
    thr = f"{100 * threshold:g} %"
    fscales = sorted({r.fault_scale for r in runs if r.fault_scale not in (None, 1.0)})
    L: list[str] = [f"# Linear reference against the JSBSim 6-DOF: {sc.name}\n\n"]
    if sc.description:
        L.append(f"{sc.description}\n\n")
    L.append("## Setup\n\n")
    x0 = ", ".join(f"{v:g}" for v in sc.x0)
    units = ", ".join(STATE_UNITS)
    law = sc.law.kind + (
        "; R switches at " + ", ".join(f"{t:g} s" for t, _ in sc.law.R_switches)
        if sc.law.R_switches
        else ""
    )
    faults = (
        "; ".join(
            f"{f.actuator} {f.kind} from {f.onset_s:g} s"
            + (f" (rho {f.rho:g})" if f.rho is not None else "")
            for f in sc.faults.faults
        )
        or "none"
    )
    L.append(
        f"- Scenario: `{sc.name}` ({path}); {sc.duration_s:g} s; law {law}; faults: {faults}; "
        f"retrim = {str(sc.retrim).lower()}.\n"
        f"- x(0) = a [{x0}] ({units}), a in {', '.join(f'{a:g}' for a in _scales(runs))}.\n"
        f"- Trim point: {tp.aircraft}, {tp.condition.speed_kt:g} kt CAS "
        f"({tp.airspeed['vt_mps']:.2f} m/s true), gamma {tp.gamma_deg:.2f} deg, "
        f"altitude {tp.condition.altitude_ft:g} ft, alpha {tp.alpha_deg:.3f} deg, "
        f"theta {tp.theta_deg:.3f} deg; frame {tp.dt:.6g} s.\n"
        f"- Model bundle: `{bundle.directory}`.\n"
    )
    for model in models:
        lm = bundle.linear_model(model)
        file = bundle.directory / (JACOBIAN_FILE if model == "jacobian" else IDENTIFIED_FILE)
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
    if fscales:
        L.append(
            "- Fault severity f: loss rho -> 1 - f (1 - rho) (an outage once f (1 - rho) >= 1); "
            "outage -> loss with rho = 1 - f for f < 1; stuck offsets (value, rate, amplitude, "
            "table values) times f; hardover, float, rate and position limits unchanged.\n"
        )
    L.append("\n## Validity envelope of the linear model\n\n")
    rows = []
    for (model, faults), value in env.items():
        sub = table[(table["model"] == model) & (table["faults"] == faults) & ~table["baseline"]]
        ok = ", ".join(f"{a:g}" for a in sub.loc[sub["within"], "scale"]) or "none"
        ok_r = ", ".join(f"{a:g}" for a in sub.loc[sub["within_drift_removed"], "scale"]) or "none"
        rows.append(
            [model, faults, _scale_text(value), ok, _scale_text(env_r.get((model, faults))), ok_r]
        )
    L.append(
        _md_table(
            [
                "model",
                "faults",
                "envelope (raw)",
                f"scales within {thr} (raw)",
                "envelope (drift removed)",
                f"scales within {thr} (drift removed)",
            ],
            rows,
        )
    )
    rows = []
    for key in env:
        for label, per in (("raw", st_env), ("drift removed", st_env_r)):
            if key in per:
                rows.append([*key, label] + [_scale_text(per[key][s]) for s in STATE_NAMES])
    L.append(f"\nPer state, the validity envelope of that state alone ({thr}):\n\n")
    L.append(_md_table(["model", "faults", "divergence", *STATE_NAMES], rows))
    for prefix, title in (("div_", "raw"), ("divr_", "drift removed")):
        sub = table[~table["baseline"]]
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
        L.append(f"\n## Validity table ({title}; divergence in % of each state's 6-DOF peak)\n\n")
        L.append(
            _md_table(
                ["model", "faults", "a", *STATE_NAMES, "worst", f"within {thr}", "6-DOF", "linear"],
                rows,
            )
        )
    L.append("\n## Figures\n\n")
    for model in models:
        p = paths.get(f"sweep_{model}")
        if p is not None:
            L.append(f"- Divergence against x(0) scale, {model}: ![]({_rel(p, out)})\n")
    L.append(
        "- Per run: trajectories of every state and input of both plants, and the running "
        "divergence per state (links in the list below).\n"
    )
    L.append("\n## Every run\n\n")
    rows = []
    for r in runs:
        first = (
            ", ".join(f"{s} {v:.2f} s" for s, v in r.first_exceed_s.items() if v is not None)
            or "never"
        )
        figs = " ".join(f"[{k}]({_rel(p, out)})" for k, p in r.figures.items()) or "–"
        rows.append(
            [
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
        )
    L.append(
        _md_table(
            [
                "run",
                "model",
                "faults",
                "a",
                "6-DOF termination",
                "linear termination",
                "both flew [s]",
                f"first > {thr} (raw)",
                "figures",
            ],
            rows,
        )
    )
    L.append("\n## What the linear model leaves out\n\n")
    L.append(UNMODELLED_DYNAMICS)
    notes = _scenario_notes(sc, bool(fscales))
    if notes:
        L.append("\nIn this scenario:\n\n" + "".join(f"- {n}\n" for n in notes))
    return "".join(L)


def _scales(runs: Sequence[ComparedRun]) -> list[float]:
    return sorted({r.scale for r in runs if not r.baseline})
