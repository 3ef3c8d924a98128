"""The closed loop: each 120 Hz frame, read x, evaluate the law, apply faults and disturbances,
write the commands, step JSBSim; the linear reference runs its own law instance alongside.

Both plants start from the scenario's x(0) (set physically on the 6-DOF), share the fault
schedule and the matched disturbance ``G(x) + F w(t)``, and log into preallocated arrays. A
plant that stops (ground, stall, envelope, non-finite, diverging estimates) keeps what it
logged; the run goes on while the other plant flies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from aftc_jsb.atomic import write_atomic, write_json_atomic
from aftc_jsb.bundle import ModelBundle
from aftc_jsb.coords import STATE_NAMES, PlantIO, paper_coordinates, set_initial_deviation
from aftc_jsb.errors import AftcError
from aftc_jsb.faults import FcsFaultLayer
from aftc_jsb.figures import figure_estimates, figure_inputs, figure_states
from aftc_jsb.law import AdaptiveLaw, ControlLaw, LqrLaw, NoControl
from aftc_jsb.linear_plant import discretize
from aftc_jsb.metrics import run_summary
from aftc_jsb.scenario import Scenario
from aftc_jsb.streams import Envelope, package_versions
from aftc_jsb.trim import TrimPoint, restore, trim_schedule

PLANTS = ("6dof", "linear")
LINEAR_LIMIT = 1e6  # |x| beyond this on the linear plant counts as divergence


@dataclass
class LawInputs:
    """Everything a law instance needs, resolved from the scenario and the bundle."""

    K_t: np.ndarray
    R: np.ndarray
    schedule: list[tuple[float, np.ndarray, np.ndarray]]
    gains_used: list[str] = field(default_factory=list)


def resolve_gains(scenario: Scenario, bundle: ModelBundle) -> LawInputs:
    """K_t for R and for each R switch (kept or re-learned, per scenario)."""
    law = scenario.law
    Q, R = np.array(law.Q), np.array(law.R)
    first = bundle.gain(Q, R)
    used = [str(bundle.gain_path(Q, R))]
    schedule = []
    K = first.K
    for t_s, R_sw in law.R_switches:
        R_sw = np.array(R_sw)
        if law.relearn_on_switch:
            K = bundle.gain(Q, R_sw).K
            used.append(str(bundle.gain_path(Q, R_sw)))
        schedule.append((float(t_s), R_sw, K))
    return LawInputs(K_t=first.K, R=R, schedule=schedule, gains_used=used)


def make_law(scenario: Scenario, gains: LawInputs, m: int) -> ControlLaw:
    """A fresh law instance (one per plant)."""
    law = scenario.law
    if law.kind == "none":
        return NoControl(m)
    if law.kind == "lqr":
        return LqrLaw(gains.K_t, gains.R, R_schedule=gains.schedule)
    return AdaptiveLaw(
        gains.K_t,
        gains.R,
        eps=law.eps,
        k4_hat0=law.k4_hat0,
        k5_hat0=law.k5_hat0,
        gamma=law.gamma_function(),
        r4=law.r4,
        r5=law.r5,
        R_schedule=gains.schedule,
    )


class RunLog:
    """Preallocated per-frame arrays for both plants; a DataFrame only after the loop."""

    def __init__(self, frames: int, n: int, m: int, input_names: tuple[str, ...]) -> None:
        self.input_names = input_names
        self.t = np.arange(frames) * 0.0
        self.frames = frames
        self.data = {
            plant: {
                "x": np.full((frames, n), np.nan),
                "u_cmd": np.full((frames, m), np.nan),
                "u_app": np.full((frames, m), np.nan),
                "disturbance": np.full((frames, m), np.nan),
                "k4_hat": np.full(frames, np.nan),
                "k5_hat": np.full(frames, np.nan),
                "norm_RKx": np.full(frames, np.nan),
                "saturated": np.zeros((frames, m), dtype=bool),
            }
            for plant in PLANTS
        }
        self.positions = np.full((frames, m), np.nan)
        self.faults = {k: np.full((frames, m), np.nan) for k in ("rho", "sigma", "u_d")}

    def frame(self, count: int) -> pd.DataFrame:
        """The first ``count`` frames as a DataFrame with columns ``<plant>.<signal>``."""
        cols: dict[str, Any] = {"t": self.t[:count]}
        for plant, d in self.data.items():
            for i, s in enumerate(STATE_NAMES):
                cols[f"{plant}.x_{s}"] = d["x"][:count, i]
            for j, s in enumerate(self.input_names):
                cols[f"{plant}.ucmd_{s}"] = d["u_cmd"][:count, j]
                cols[f"{plant}.u_{s}"] = d["u_app"][:count, j]
                cols[f"{plant}.dist_{s}"] = d["disturbance"][:count, j]
                cols[f"{plant}.sat_{s}"] = d["saturated"][:count, j]
            for k in ("k4_hat", "k5_hat", "norm_RKx"):
                cols[f"{plant}.{k}"] = d[k][:count]
        for j, s in enumerate(self.input_names):
            cols[f"6dof.pos_{s}"] = self.positions[:count, j]
            for k, arr in self.faults.items():
                cols[f"fault.{k}_{s}"] = arr[:count, j]
        return pd.DataFrame(cols)


@dataclass
class RunResult:
    """A finished (or stopped) run: the log, per-plant terminations, and what it used."""

    scenario: Scenario
    log: pd.DataFrame
    terminations: dict[str, str]
    plants: tuple[str, ...]
    info: dict[str, Any]


class _SixDof:
    """The JSBSim plant in the loop."""

    def __init__(self, point: TrimPoint, scenario: Scenario, envelope: Envelope) -> None:
        self.sim = restore(point)
        self.coords = paper_coordinates(point, self.sim.profile)
        self.schedule = None
        if scenario.retrim:  # measure x and u from the local trim along the glide path
            distance = 1.2 * point.airspeed["vt_mps"] * scenario.duration_s
            self.schedule = trim_schedule(point, distance)
        self.io = PlantIO(self.sim, self.coords, self.schedule)
        self.envelope = envelope
        for name, value in scenario.wind.jsbsim_settings().items():
            self.sim.set(name, value)
        set_initial_deviation(self.sim, self.coords, point, np.array(scenario.x0))
        self.layer = FcsFaultLayer(self.sim, scenario.faults, self.coords.position_trim)
        self.ref = scenario.faults.reference_deviation(self.coords.position_trim)
        profile = self.sim.profile
        self.dist_set = []
        if profile.fault_layer:
            for ch in profile.inputs:
                unit = "pct" if ch.unit == "%" else "deg"
                prefix = ch.fault_prefix.rsplit("/", 1)[0]
                setter = self.sim.prop(f"{prefix}/disturbance-{unit}", writable=True).set
                self.dist_set.append((setter, ch.position_per_unit))
        self.sat_get = [
            self.sim.prop(f"{ch.actuator}/saturated").get if ch.actuator else None
            for ch in profile.inputs
        ]
        self.agl = self.sim.prop("position/h-agl-ft").get
        self.alpha = self.sim.prop("aero/alpha-deg").get
        self.wow = [self.sim.prop(f"gear/unit[{i}]/WOW").get for i in range(self._n_gear())]
        self.gust = scenario.wind if scenario.wind.gust_kt > 0 else None
        self.u_path = np.zeros(self.coords.m)

    def _n_gear(self) -> int:
        i = 0
        while self.sim.has(f"gear/unit[{i}]/WOW"):
            i += 1
        return i

    def stop_reason(self, x: np.ndarray) -> str | None:
        """Ground contact, stall, envelope or non-finite state."""
        for get in self.wow:
            if get() > 0.5:
                return "ground contact (weight on wheels)"
        return self.envelope.violation(x, self.alpha(), self.agl())


def run(
    scenario: Scenario,
    plant: str = "both",
    bundle: ModelBundle | None = None,
    linear_model: str | None = None,
    envelope: Envelope | None = None,
) -> RunResult:
    """Run ``scenario`` on the 6-DOF, the linear reference, or both side by side."""
    plants = {"both": PLANTS, "6dof": ("6dof",), "linear": ("linear",)}.get(plant)
    if plants is None:
        raise AftcError(f"plant must be 6dof, linear or both, not {plant!r}")
    bundle = bundle or ModelBundle.open(scenario.models_dir())
    point = bundle.trim_point
    if point.aircraft != scenario.aircraft:
        raise AftcError(
            f"scenario is for {scenario.aircraft}, bundle {bundle.directory} for {point.aircraft}"
        )
    model = bundle.linear_model(linear_model or scenario.linear_model)
    if list(model.input_names) != list(scenario.input_names):
        raise AftcError(f"linear model inputs {model.input_names} != {scenario.input_names}")
    gains = resolve_gains(scenario, bundle) if scenario.law.kind != "none" else None
    m = len(scenario.input_names)
    env = envelope or Envelope()
    loop = _Loop(scenario, point, model, gains, plants, env, m)
    count = loop.run()
    info = {
        "bundle": str(bundle.directory),
        "linear_model": model.method,
        "gains": gains.gains_used if gains else [],
        "dt": point.dt,
        "frames": count,
        "fault_injection": loop.injection,
    }
    return RunResult(scenario, loop.log.frame(count), loop.terminations, plants, info)


def _deviation_limits(sim: Any, coords: Any) -> np.ndarray | None:
    """Position limits as deviations from trim (rows: min, max), for saturation flags."""
    profile = sim.profile
    if not all(len(ch.limits) >= 2 for ch in profile.inputs):
        return None
    lo = [sim.get(ch.limits[0]) * ch.position_per_unit for ch in profile.inputs]
    hi = [sim.get(ch.limits[1]) * ch.position_per_unit for ch in profile.inputs]
    trim = np.array(coords.position_trim)
    return np.array([np.array(lo) - trim, np.array(hi) - trim])


class _Loop:
    """The per-frame loop; state kept in preallocated arrays."""

    def __init__(self, scenario, point, model, gains, plants, envelope, m) -> None:  # noqa: ANN001
        self.scenario, self.plants, self.m = scenario, plants, m
        self.dt = point.dt
        self.frames = int(round(scenario.duration_s / self.dt))
        n = len(STATE_NAMES)
        self.log = RunLog(self.frames, n, m, scenario.input_names)
        self.log.t[:] = np.arange(self.frames) * self.dt
        self.faults = scenario.faults
        self.dist = scenario.disturbance
        self.terminations = {p: "completed" for p in plants}
        self.alive = {p: True for p in plants}
        self.laws = {p: make_law(scenario, gains, m) if gains else NoControl(m) for p in plants}
        self.six = _SixDof(point, scenario, envelope) if "6dof" in plants else None
        self.injection = self._injection_note()
        disc = discretize(model.a, model.b, self.dt)
        self.Phi, self.Gamma = disc.Phi, disc.Gamma
        coords = paper_coordinates(point)
        self.ref = scenario.faults.reference_deviation(coords.position_trim)
        self.lin_limits = _deviation_limits(self.six.sim if self.six else restore(point), coords)
        self.x = {p: np.array(scenario.x0, dtype=float) for p in plants}
        self.u = {p: np.zeros(m) for p in plants}
        self.uc = {p: np.zeros(m) for p in plants}
        self.d = {p: np.zeros(m) for p in plants}
        self.rho, self.sigma, self.u_d = np.ones(m), np.zeros(m), np.zeros(m)
        self.x_next, self.gu = np.zeros(n), np.zeros(n)

    def _injection_note(self) -> str:
        if self.six is None:
            return "linear plant only"
        if self.six.layer.on_command_path:
            return "command path (aircraft has no FCS fault layer)"
        return "FCS fault layer (before each actuator)"

    def run(self) -> int:
        """Every frame until the end or until both plants stop; returns frames logged."""
        k = 0
        try:
            for k in range(self.frames):
                t = k * self.dt
                self.faults.evaluate(t, self.rho, self.sigma, self.u_d)
                self._log_faults(k)
                if self.six is not None and self.alive["6dof"]:
                    self._six_frame(k, t)
                if "linear" in self.plants and self.alive["linear"]:
                    self._linear_frame(k, t)
                if not any(self.alive.values()):
                    return k + 1
        except KeyboardInterrupt:
            for p in self.plants:
                if self.alive[p]:
                    self.terminations[p] = f"interrupted at t = {k * self.dt:.3f} s"
            return k
        return self.frames

    def _log_faults(self, k: int) -> None:
        lf = self.log.faults
        lf["rho"][k], lf["sigma"][k], lf["u_d"][k] = self.rho, self.sigma, self.u_d

    def _stop(self, plant: str, reason: str, t: float) -> None:
        self.alive[plant] = False
        self.terminations[plant] = f"{reason} at t = {t:.3f} s"

    def _six_frame(self, k: int, t: float) -> None:
        six, x, u, d = self.six, self.x["6dof"], self.u["6dof"], self.d["6dof"]
        law, rec = self.laws["6dof"], self.log.data["6dof"]
        six.io.read_state(x)
        reason = six.stop_reason(x) or (law.reason if law.diverged else None)
        if reason:
            self._stop("6dof", reason, t)
            return
        law.compute(t, x, u)
        try:
            self.dist.evaluate(t, x, d)
        except (ArithmeticError, ValueError) as exc:
            self._stop("6dof", f"disturbance expression failed ({exc})", t)
            return
        self._write_six_commands(t, u, d)
        if six.gust is not None and k == int(round(six.gust.gust_start_s / self.dt)):
            six.sim.set_many(six.gust.gust_settings())
        six.sim.run()
        rec["x"][k], rec["u_cmd"][k], rec["disturbance"][k] = x, u, d
        six.io.read_applied(rec["u_app"][k])
        self.log.positions[k] = six.io.read_raw_positions()
        for j, get in enumerate(six.sat_get):
            if get is not None:
                rec["saturated"][k, j] = get() > 0.5
        law.advance(t, x, self.dt)
        rec["k4_hat"][k], rec["k5_hat"][k] = law.k4_hat, law.k5_hat
        rec["norm_RKx"][k] = getattr(law, "norm_RKx", math.nan)

    def _write_six_commands(self, t: float, u: np.ndarray, d: np.ndarray) -> None:
        six = self.six
        if six.layer.on_command_path:  # eq. 17 and the matched disturbance in Python
            self.faults.apply(u, six.ref, self.rho, self.sigma, self.u_d, six.u_path)
            six.u_path += d
            six.io.write_command(six.u_path)
            return
        six.layer.write(t, self.rho, self.sigma, self.u_d)
        for j, (setter, per_unit) in enumerate(six.dist_set):
            setter(d[j] / per_unit)
        six.io.write_command(u)

    def _linear_frame(self, k: int, t: float) -> None:
        x, u, uc, d = self.x["linear"], self.u["linear"], self.uc["linear"], self.d["linear"]
        law, rec = self.laws["linear"], self.log.data["linear"]
        if law.diverged or not math.isfinite(x.sum()) or np.abs(x).max() > LINEAR_LIMIT:
            self._stop("linear", law.reason if law.diverged else "linear state diverged", t)
            return
        law.compute(t, x, u)
        try:
            self.dist.evaluate(t, x, d)
        except (ArithmeticError, ValueError) as exc:
            self._stop("linear", f"disturbance expression failed ({exc})", t)
            return
        self.faults.apply(u, self.ref, self.rho, self.sigma, self.u_d, uc)
        uc += d
        rec["x"][k], rec["u_cmd"][k], rec["u_app"][k], rec["disturbance"][k] = x, u, uc, d
        if self.lin_limits is not None:
            rec["saturated"][k] = (uc < self.lin_limits[0]) | (uc > self.lin_limits[1])
        np.dot(self.Phi, x, out=self.x_next)
        np.dot(self.Gamma, uc, out=self.gu)
        self.x_next += self.gu
        law.advance(t, x, self.dt)
        x[:] = self.x_next
        rec["k4_hat"][k], rec["k5_hat"][k] = law.k4_hat, law.k5_hat
        rec["norm_RKx"][k] = getattr(law, "norm_RKx", math.nan)


def fault_onset(scenario: Scenario) -> float | None:
    """The first fault onset (the 'before/after the fault' split of the summary)."""
    onsets = scenario.faults.onsets()
    return onsets[0] if onsets else None


def save_run(result: RunResult, out: str | Path) -> dict[str, Path]:
    """Write log.parquet, summary.json and the figures into ``out`` (atomically)."""
    out = Path(out)
    sc = result.scenario
    dt = float(result.info["dt"])
    summary = {
        "scenario": sc.to_dict(),
        "info": result.info,
        "plants": run_summary(
            result.log, result.plants, sc.input_names, fault_onset(sc), result.terminations, dt
        ),
        "versions": package_versions(),
    }
    paths = {
        "log": write_atomic(
            out / "log.parquet", lambda tmp: result.log.to_parquet(tmp, index=False)
        )
    }
    paths["summary"] = write_json_atomic(out / "summary.json", _json_safe(summary))
    events = sorted({*sc.faults.onsets(), *(t for t, _ in sc.law.R_switches)})
    units = {n: u for n, u in zip(sc.input_names, _input_units(sc), strict=True)}
    title = sc.name
    paths["fig1"] = figure_estimates(
        result.log, result.plants, events, title, out / "fig1_estimates.png"
    )
    paths["fig2"] = figure_states(result.log, result.plants, events, title, out / "fig2_states.png")
    paths["fig3"] = figure_inputs(
        result.log, result.plants, sc.input_names, units, events, title, out / "fig3_inputs.png"
    )
    return paths


def _input_units(sc: Scenario) -> list[str]:
    from aftc_jsb.sim import load_profile

    return [ch.unit for ch in load_profile(sc.aircraft).inputs]


def _json_safe(obj: Any) -> Any:
    """NaN and infinity become null (JSON has neither)."""
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, float | np.floating):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer | np.bool_):
        return obj.item()
    return obj


def run_and_save(
    scenario: Scenario, out: str | Path, plant: str = "both", bundle: ModelBundle | None = None
) -> tuple[RunResult, dict[str, Path]]:
    """Run and write the outputs; a run that stops early still writes everything."""
    result = run(scenario, plant=plant, bundle=bundle)
    return result, save_run(result, out)
