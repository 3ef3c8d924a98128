"""The closed loop: each 120 Hz frame, read x, evaluate the law, apply faults and disturbances,
write the commands, step JSBSim; the linear reference runs its own law instance alongside.

Both plants start from the scenario's x(0) (set physically on the 6-DOF), share the fault
schedule and the matched disturbance ``G(x) + F w(t)``, and log into preallocated arrays. A
plant that stops (ground, stall, envelope, non-finite, diverging estimates) keeps what it
logged; the run goes on while the other plant flies.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from threadpoolctl import threadpool_limits

from aftc_jsb.analysis.figures import figure_estimates, figure_inputs, figure_states
from aftc_jsb.analysis.metrics import run_summary
from aftc_jsb.atomic import write_atomic, write_json_atomic
from aftc_jsb.errors import AftcError
from aftc_jsb.learning.bundle import ModelBundle
from aftc_jsb.loop import kernel
from aftc_jsb.loop.law import DEFAULT_BOUND, AdaptiveLaw, ControlLaw, LqrLaw, NoControl
from aftc_jsb.plant.coords import (
    STATE_NAMES,
    STATE_PROPERTIES,
    paper_coordinates,
    set_initial_deviation,
)
from aftc_jsb.plant.linear_plant import discretize
from aftc_jsb.plant.trim import TrimPoint, restore, trim_schedule
from aftc_jsb.scenario.disturbances import MatchedDisturbance
from aftc_jsb.scenario.faults import FcsFaultLayer
from aftc_jsb.scenario.parse import Scenario
from aftc_jsb.sysid.streams import Envelope, package_versions

PLANTS = ("6dof", "linear")
LawFactory = Callable[["Scenario", "LawInputs | None", int], ControlLaw]
LINEAR_LIMIT = 1e6  # |x| beyond this on the linear plant counts as divergence
GEAR_CHECK_AGL_FT = 30.0  # weight-on-wheels is read only below this height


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
    """Preallocated per-frame arrays for both plants (kernel layout); a DataFrame only after
    the loop."""

    def __init__(self, frames: int, n: int, m: int, input_names: tuple[str, ...]) -> None:
        self.input_names, self.m, self.frames = input_names, m, frames
        self.t = np.arange(frames) * 0.0
        self.LL = np.full((2, frames, kernel.log_columns(m, True)), np.nan)  # kernel layout
        self.data = {"6dof": self.LL[0], "linear": self.LL[1]}
        self.faults = {k: np.full((frames, m), np.nan) for k in ("rho", "sigma", "u_d")}
        self.linear_saturation = np.zeros((frames, m), dtype=bool)

    def frame(self, count: int) -> pd.DataFrame:
        """The first ``count`` frames as a DataFrame with columns ``<plant>.<signal>``."""
        n, m = len(STATE_NAMES), self.m
        cols: dict[str, Any] = {"t": self.t[:count]}
        for plant, L in self.data.items():
            L = L[:count]
            for i, s in enumerate(STATE_NAMES):
                cols[f"{plant}.x_{s}"] = L[:, i]
            for j, s in enumerate(self.input_names):
                cols[f"{plant}.ucmd_{s}"] = L[:, n + j]
                cols[f"{plant}.u_{s}"] = L[:, n + m + j]
                cols[f"{plant}.dist_{s}"] = L[:, n + 2 * m + j]
            for i, k in enumerate(("k4_hat", "k5_hat", "norm_RKx")):
                cols[f"{plant}.{k}"] = L[:, n + 3 * m + i]
            if plant == "6dof":
                for j, s in enumerate(self.input_names):
                    cols[f"6dof.pos_{s}"] = L[:, n + 3 * m + 3 + j]
            sat = self.saturation(plant, count)
            for j, s in enumerate(self.input_names):
                cols[f"{plant}.sat_{s}"] = sat[:, j]
        for j, s in enumerate(self.input_names):
            for k, arr in self.faults.items():
                cols[f"fault.{k}_{s}"] = arr[:count, j]
        return pd.DataFrame(cols)

    def saturation(self, plant: str, count: int) -> np.ndarray:
        """Saturation flags: JSBSim's actuator flags; for the linear plant the 6-DOF limits."""
        n, m = len(STATE_NAMES), self.m
        if plant == "6dof":
            return self.data["6dof"][:count, n + 3 * m + 3 + m :] > 0.5
        return self.linear_saturation[:count]


@dataclass
class RunResult:
    """A finished (or stopped) run: the log, per-plant terminations, and what it used."""

    scenario: Scenario
    log: pd.DataFrame
    terminations: dict[str, str]
    plants: tuple[str, ...]
    info: dict[str, Any]


class _SixDof:
    """The JSBSim plant in the loop: cached getters and setters, packed constants."""

    def __init__(self, point: TrimPoint, scenario: Scenario, envelope: Envelope) -> None:
        self.sim = restore(point)
        self.coords = c = paper_coordinates(point, self.sim.profile)
        self.schedule = None
        if scenario.retrim:  # measure x and u from the local trim along the glide path
            distance = 1.2 * point.airspeed["vt_mps"] * scenario.duration_s
            self.schedule = trim_schedule(point, distance)
        self.envelope = envelope
        for name, value in scenario.wind.jsbsim_settings().items():
            self.sim.set(name, value)
        set_initial_deviation(self.sim, c, point, np.array(scenario.x0))
        self.layer = FcsFaultLayer(self.sim, scenario.faults, c.position_trim)
        profile = self.sim.profile
        self.dist_set = []
        if profile.fault_layer:
            for ch in profile.inputs:
                unit = "pct" if ch.unit == "%" else "deg"
                prefix = ch.fault_prefix.rsplit("/", 1)[0]
                setter = self.sim.prop(f"{prefix}/disturbance-{unit}", writable=True).set
                self.dist_set.append((setter, ch.position_per_unit))
        prop = self.sim.prop
        self.raw_get = [prop(p).get for p in STATE_PROPERTIES]
        self.terrain_ft = self.sim.get("position/terrain-elevation-asl-ft")  # flat terrain
        self.wow = [prop(f"gear/unit[{i}]/WOW").get for i in range(self._n_gear())]
        self.pos_get = [prop(p).get for p in c.position_properties]
        self.writes = [  # (setter, base, index into the kernel's command vector)
            (prop(p, writable=True).set, base, j)
            for j, (props, bases) in enumerate(
                zip(c.command_properties, c.command_base, strict=True)
            )
            for p, base in zip(props, bases, strict=True)
        ]
        if profile.fault_layer and scenario.disturbance.active:
            self.writes += [(setter, 0.0, c.m + j) for j, (setter, _) in enumerate(self.dist_set)]
        self.step = self.sim.step_function()
        self.alpha, self.agl = prop("aero/alpha-deg").get, prop("position/h-agl-ft").get
        self.gust = scenario.wind
        self.gust_frame = (
            int(round(scenario.wind.gust_start_s / point.dt)) if scenario.wind.gust_kt > 0 else -1
        )
        ref = scenario.faults.reference_deviation(c.position_trim)
        self.C = np.concatenate(
            [
                [c.vt0_mps, c.alpha0_deg, c.theta0_deg, c.h0_m, c.tan_gamma0],
                [
                    envelope.max_abs_dv_mps,
                    envelope.max_abs_dalpha_deg,
                    0.0,
                    envelope.max_abs_dtheta_deg,
                    envelope.max_abs_dh_m,
                    envelope.alpha_max_deg,
                    envelope.min_agl_ft,
                ],
                [0.0, 1.0 if self.layer.on_command_path else 0.0],
                c.command_per_unit,
                c.position_per_unit,
                c.position_trim,
                ref,
            ]
        )
        if self.schedule is not None:
            ds, self.tx, self.tu = _schedule_tables(self.schedule, c.input_names)
            self.C[kernel.C_DS] = ds
        else:
            self.tx, self.tu = np.zeros((2, 5)), np.zeros((2, c.m))

    def _n_gear(self) -> int:
        i = 0
        while self.sim.has(f"gear/unit[{i}]/WOW"):
            i += 1
        return i

    def ground_contact(self) -> bool:
        """Weight on any wheel."""
        return any(get() > 0.5 for get in self.wow)

    def stop_reason(self, code: int, x: np.ndarray) -> str:
        """Words for a kernel stop code."""
        if code == 8 or self.ground_contact():
            return "ground contact (weight on wheels)"
        if code == 10:
            return "adaptive estimates diverged"
        return self.envelope.violation(x, self.alpha(), self.agl()) or f"stop code {code}"


def _schedule_tables(schedule, input_names) -> tuple[float, np.ndarray, np.ndarray]:  # noqa: ANN001
    s = np.array(schedule.distance_m)
    zeros = np.zeros(len(s))
    tx = np.stack([schedule.dv, schedule.dalpha, zeros, schedule.dtheta, zeros], 1)
    tu = np.stack([schedule.inputs[n] for n in input_names], 1)
    return float(s[1] - s[0]), tx, tu


def run(
    scenario: Scenario,
    plant: str = "both",
    bundle: ModelBundle | None = None,
    linear_model: str | None = None,
    envelope: Envelope | None = None,
    law: LawFactory | None = None,
) -> RunResult:
    """Run ``scenario`` on the 6-DOF, the linear reference, or both side by side.

    ``law``: your own control law instead of the scenario's: a callable
    ``(scenario, gains, m) -> ControlLaw`` (see :mod:`aftc_jsb.loop.law`) called once per plant;
    ``gains`` holds the learned K_t and R schedule. It runs in Python each frame (about
    35 us more per frame, both plants, than the compiled built-in laws); faults,
    disturbances, stops and outputs are the same.
    """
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
    with threadpool_limits(1, user_api="blas"):  # an idle OpenBLAS thread spins on a core
        loop = _Loop(scenario, point, model, gains, plants, env, m, law)
        count = loop.run()
    info = {
        "bundle": str(bundle.directory),
        "linear_model": model.method,
        "gains": gains.gains_used if gains else [],
        "dt": point.dt,
        "frames": count,
        "fault_injection": loop.injection,
        "law": "external (Python)" if law else scenario.law.kind,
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
    """The per-frame loop. Time-only terms are tabulated before it; per frame only JSBSim
    property reads/writes and compiled kernels (:mod:`aftc_jsb.loop.kernel`) run, into
    preallocated arrays."""

    def __init__(self, scenario, point, model, gains, plants, envelope, m, law=None) -> None:  # noqa: ANN001
        self.scenario, self.plants, self.m = scenario, plants, m
        self.dt = point.dt
        self.frames = int(round(scenario.duration_s / self.dt))
        n = len(STATE_NAMES)
        self.log = RunLog(self.frames, n, m, scenario.input_names)
        self.log.t[:] = np.arange(self.frames) * self.dt
        self.dist = scenario.disturbance
        self.g_active = bool(self.dist.G)
        self.terminations = {p: "completed" for p in plants}
        self.alive = {p: True for p in plants}
        self._tabulate(scenario, gains, m)
        self.external = {p: law(scenario, gains, m) for p in plants} if law else None
        if self.external:
            self.kind = kernel.LAW_EXTERNAL
        kernel.warm_up(m)
        self.six = _SixDof(point, scenario, envelope) if "6dof" in plants else None
        self.injection = self._injection_note()
        disc = discretize(model.a, model.b, self.dt)
        self.Phi, self.Gamma = disc.Phi, disc.Gamma
        coords = paper_coordinates(point)
        self.ref = scenario.faults.reference_deviation(coords.position_trim)
        sim = self.six.sim if self.six else restore(point)
        self.lin_limits = _deviation_limits(sim, coords)
        self.F_lin = self._emulate_jsbsim_faults(sim, coords) if "linear" in plants else self.F

        self.layer_on = self.six is not None and not self.six.layer.on_command_path
        self.six_on, self.lin_on = "6dof" in plants, "linear" in plants
        self._pack(scenario, m, n)

        self.diverged_index = n + 3 * m + 2
        self.fw_on = bool(self.F[3].any())

    def _pack(self, scenario: Scenario, m: int, n: int) -> None:
        """The packed arrays the frame kernel takes (see kernel.frame), and views into them."""
        six, size = self.six, kernel.work_size(m)
        self.FT = np.stack([self.F, self.F_lin])
        C6 = six.C if six else np.ones(kernel.C_INPUTS + 4 * m)
        terrain = six.terrain_ft if six else 0.0
        self.Cp = np.concatenate([C6, self.lp, self.ref, [terrain]])
        self.IO = np.zeros(7 + 3 * m)
        self.pos, self.cmd = self.IO[7 : 7 + m], self.IO[7 + m : 7 + 3 * m]
        tx = six.tx if six else np.zeros((2, n))
        tu = six.tu if six else np.zeros((2, m))
        self.TT = np.hstack([tx, tu])
        self.W = np.zeros((2, size + n))
        self.S6, self.Sl = self.W[0, :size], self.W[1, :size]
        for S in (self.S6, self.Sl):
            S[:n] = scenario.x0
            adaptive = scenario.law.kind == "adaptive"  # other laws have no estimates to log
            S[n + 3 * m] = scenario.law.k4_hat0 if adaptive else math.nan
            S[n + 3 * m + 1] = scenario.law.k5_hat0 if adaptive else math.nan
        self.x_view = {"6dof": self.S6[:n], "linear": self.Sl[:n]}
        self.PG = np.hstack([self.Phi, self.Gamma])
        self.G = kernel.pack_program(tuple(g.source for g in self.dist.G))
        self.lp_view = self.Cp[len(C6) : len(C6) + 5]
        self.prev_x6, self.prev_xl = np.zeros(n), np.zeros(n)
        self.kargs = (
            self.kind,
            self.M_tab,
            self.seg,
            self.gam,
            self.FT,
            self.Cp,
            self.IO,
            self.TT,
            self.W,
            self.log.LL,
            self.PG,
            self.G,
        )

    def _tabulate(self, scenario: Scenario, gains: LawInputs | None, m: int) -> None:
        """Faults (eq. 17), gamma(t), F w(t) and the (R, K_t) segment for every frame."""
        N, faults = self.frames, scenario.faults
        F = self.F = np.zeros((7, N, m))  # rho, sigma, u_d, F w(t), limits (see kernel)
        F[0] = 1.0
        F[4], F[5], F[6] = -np.inf, np.inf, np.inf
        self.gam = np.full(N, 1.0)
        t = self.log.t
        zero_x = np.zeros(len(STATE_NAMES))
        only_w = MatchedDisturbance(w=self.dist.w, F=self.dist.F)
        gamma = scenario.law.gamma_function() if scenario.law.kind == "adaptive" else None
        for k in range(N):
            faults.evaluate(t[k], F[0, k], F[1, k], F[2, k])
            if only_w.active:
                only_w.evaluate(t[k], zero_x, F[3, k])
            if gamma is not None:
                self.gam[k] = gamma(t[k])
        changed = np.ones(N, dtype=bool)
        changed[1:] = np.any(np.diff(F[:3], axis=1) != 0, axis=(0, 2))
        self.fault_changed = changed
        times = {f.onset_s for f in faults.jsbsim_only()}
        times |= {f.end_s for f in faults.jsbsim_only() if f.end_s is not None}
        self.malfunction_frames = {int(round(ts / self.dt)) for ts in times} | {0}
        for i, key in enumerate(("rho", "sigma", "u_d")):
            self.log.faults[key][:] = F[i]
        self.kind, self.M_tab, self.seg, self.lp = _law_tables(scenario, gains, m, t, self.dt)

    def _emulate_jsbsim_faults(self, sim: Any, coords: Any) -> np.ndarray:
        """The linear plant's tables with JSBSim-only faults emulated on u_c: float (surface
        at 0), hardover (at the limit on the trim side), reduced position or rate limits."""
        F = self.F.copy()
        t = self.log.t
        trim = np.array(coords.position_trim)
        for f in self.scenario.faults.jsbsim_only():
            j = self.scenario.input_names.index(f.actuator)
            ch = sim.profile.channel(f.actuator)
            on = (t >= f.onset_s) & ((t < f.end_s) if f.end_s is not None else True)
            if f.kind in ("float", "hardover"):
                lo, hi = (sim.get(p) * ch.position_per_unit for p in ch.limits[:2])
                target = 0.0 if f.kind == "float" else (hi if trim[j] >= 0 else lo)
                F[0, on, j], F[1, on, j], F[2, on, j] = 0.0, 1.0, target - trim[j] - self.ref[j]
            elif f.kind == "position_limit":
                lo, hi = f.position_limits
                F[4, on, j], F[5, on, j] = lo - trim[j], hi - trim[j]
            elif f.kind == "rate_limit":
                F[6, on, j] = f.rate_limit
        return F

    def _injection_note(self) -> str:
        if self.six is None:
            return "linear plant only"
        if self.six.layer.on_command_path:
            return "command path (aircraft has no FCS fault layer)"
        return "FCS fault layer (before each actuator)"

    def run(self) -> int:
        """Every frame until the end or until both plants stop; returns frames logged.

        Per frame: read the 6-DOF's state and positions, one compiled call
        (:func:`aftc_jsb.kernel.frame`), write the commands, JSBSim's step.
        """
        k, count = 0, self.frames
        try:
            step = self._frame_external if self.external else self._frame
            for k in range(self.frames):
                if not step(k):
                    count = k + 1
                    break
        except KeyboardInterrupt:
            for p in self.plants:
                if self.alive[p]:
                    self.terminations[p] = f"interrupted at t = {k * self.dt:.3f} s"
            count = k
        if self.six_on:  # the last frame's log and estimates
            self._read_positions()
            self._six_after(count - 1)

        self._finish()
        return count

    def _read_positions(self) -> None:
        self.pos[:] = [get() for get in self.six.pos_get]

    def _six_after(self, k: int) -> None:
        """Log frame k of the 6-DOF and advance its estimates (its step has run)."""
        kernel.six_after(
            k, self.kind, self.gam, self.lp_view, self.F, self.Cp, self.pos, self.S6, self.log.LL[0]
        )

    def _frame(self, k: int) -> bool:
        """One frame of both plants; False once neither flies."""
        six, six_on = self.six, self.six_on
        if six_on:
            self.IO[:6] = [get() for get in six.raw_get]
            if k > 0:
                self._read_positions()
            if self.IO[4] - six.terrain_ft < GEAR_CHECK_AGL_FT and six.ground_contact():
                if k > 0:
                    self._six_after(k - 1)
                self._stop("6dof", "ground contact (weight on wheels)", k)
                six_on = False
        flags = (1 if six_on else 0) | (2 if self.lin_on else 0)
        code, big = _frame_kernel(k, flags, *self.kargs)
        if code:
            self._stop("6dof", six.stop_reason(code, self.x_view["6dof"]), k)
        elif six_on:
            self._write_and_step(k)
        if self.lin_on and (big > LINEAR_LIMIT or self.Sl[self.diverged_index]):
            reason = "linear state diverged" if big > LINEAR_LIMIT else None
            self._stop("linear", reason or _estimate_reason(self.Sl, self.m), k + 1)
        return self.six_on or self.lin_on

    def _write_and_step(self, k: int) -> None:
        """The 6-DOF's side of frame k after the kernel: fault layer (on the frames it
        changes), command and disturbance properties, gust start, JSBSim's step."""
        six = self.six
        if self.layer_on and (self.fault_changed[k] or k in self.malfunction_frames):
            self._six_fault_layer(k)
        cmd = self.cmd.tolist()
        for setter, base, j in six.writes:
            setter(base + cmd[j])
        if k == six.gust_frame:
            six.sim.set_many(six.gust.gust_settings())
        six.step()

    def _frame_external(self, k: int) -> bool:
        """One frame with a Python ControlLaw per plant (the slow path of ``run(law=...)``)."""
        six, six_on, n, m = self.six, self.six_on, len(STATE_NAMES), self.m
        st = n + 3 * m
        t = k * self.dt
        if six_on:
            self.IO[:6] = [get() for get in six.raw_get]
            self.IO[6] = self.IO[4] - six.terrain_ft
            if k > 0:
                self._read_positions()
                self._six_after(k - 1)
                self.external["6dof"].advance((k - 1) * self.dt, self.prev_x6, self.dt)
            code = (
                8
                if (self.IO[6] < GEAR_CHECK_AGL_FT and six.ground_contact())
                else (
                    kernel.six_state(
                        self.IO[:7], self.Cp, self.TT[:, :n], self.TT[:, n:], self.S6, m
                    )
                )
            )
            law6 = self.external["6dof"]
            if code or law6.diverged:
                self._stop(
                    "6dof",
                    law6.reason
                    if law6.diverged and not code
                    else six.stop_reason(code, self.x_view["6dof"]),
                    k,
                )
                six_on = False
            else:
                self.prev_x6[:] = self.S6[:n]
                law6.compute(t, self.prev_x6, self.S6[n : n + m])
                self.S6[st], self.S6[st + 1] = law6.k4_hat, law6.k5_hat
                self.S6[st + 3] = getattr(law6, "norm_RKx", math.nan)
        lin_on = self.lin_on
        if lin_on:
            lawl = self.external["linear"]
            self.prev_xl[:] = self.Sl[:n]
            lawl.compute(t, self.prev_xl, self.Sl[n : n + m])
            self.Sl[st], self.Sl[st + 1] = lawl.k4_hat, lawl.k5_hat
            self.Sl[st + 3] = getattr(lawl, "norm_RKx", math.nan)
        flags = (1 if six_on else 0) | (2 if lin_on else 0)
        big = kernel.frame_external(k, flags, *self.kargs[1:])  # the same arrays, no law kind
        if six_on:
            self._write_and_step(k)
        if lin_on:
            lawl.advance(t, self.prev_xl, self.dt)
            if big > LINEAR_LIMIT or lawl.diverged:
                self._stop(
                    "linear", "linear state diverged" if big > LINEAR_LIMIT else lawl.reason, k + 1
                )
        return self.six_on or self.lin_on

    def _finish(self) -> None:
        """Saturation flags after the loop, from the logs: on the 6-DOF an actuator output at
        its position limit (nominal or fault-reduced; JSBSim's ``saturated``), on the linear
        plant a u_c beyond the 6-DOF's limits."""
        if self.lin_limits is None:
            return
        n, m = len(STATE_NAMES), self.m
        lo = np.maximum(self.lin_limits[0], self.F_lin[4])  # (frames, m): nominal or reduced
        hi = np.minimum(self.lin_limits[1], self.F_lin[5])
        with np.errstate(invalid="ignore"):
            if "linear" in self.plants:
                uc = self.log.data["linear"][:, n + m : n + 2 * m]
                self.log.linear_saturation = (uc < lo) | (uc > hi)
            if self.six is not None:
                L = self.log.data["6dof"]
                applied = L[:, n + 3 * m + 3 : n + 3 * m + 3 + m] * self.six.C[
                    kernel.C_INPUTS + m : kernel.C_INPUTS + 2 * m
                ] - np.array(self.six.coords.position_trim)
                tol = 1e-6
                sat = (applied <= lo + tol) | (applied >= hi - tol)
                L[:, n + 3 * m + 3 + m :] = np.where(np.isnan(applied), np.nan, sat)

    def _stop(self, plant: str, reason: str, k: int) -> None:
        self.alive[plant] = False
        self.six_on = self.alive.get("6dof", False)
        self.lin_on = self.alive.get("linear", False)
        self.terminations[plant] = f"{reason} at t = {k * self.dt:.3f} s"

    def _six_fault_layer(self, k: int) -> None:
        """eq. 17 parameters and JSBSim malfunctions into the FCS, on the frames they change."""
        six = self.six
        if self.fault_changed[k]:
            six.layer.write(k * self.dt, self.F[0, k], self.F[1, k], self.F[2, k])
        if k in self.malfunction_frames:
            six.layer.switch_malfunctions(k * self.dt)


_frame_kernel = kernel.frame


def _estimate_reason(S: np.ndarray, m: int) -> str:
    st = len(STATE_NAMES) + 3 * m
    return (
        f"adaptive estimates diverged (k4_hat = {S[st]:.3g}, k5_hat = {S[st + 1]:.3g}, "
        f"bound {DEFAULT_BOUND:.3g})"
    )


def _law_tables(scenario: Scenario, gains: LawInputs | None, m: int, t: np.ndarray, dt: float):  # noqa: ANN202
    """Law kind, the stacked [K_t; R K_t] per segment, the segment of each frame, parameters."""
    law = scenario.law
    n = len(STATE_NAMES)
    if gains is None or law.kind == "none":
        return (
            kernel.LAW_NONE,
            np.zeros((1, 2 * m, n)),
            np.zeros(len(t), dtype=np.int64),
            np.array([1.0, 1.0, 1.0, DEFAULT_BOUND, dt]),
        )
    segments = [(gains.R, gains.K_t)] + [(R, K) for _, R, K in gains.schedule]
    M_tab = np.stack([np.vstack((K, R @ K)) for R, K in segments])
    starts = np.array([ts for ts, _, _ in gains.schedule])
    seg = np.searchsorted(starts, t, side="right").astype(np.int64)
    kind = kernel.LAW_ADAPTIVE if law.kind == "adaptive" else kernel.LAW_LQR
    return kind, M_tab, seg, np.array([law.eps, law.r4, law.r5, DEFAULT_BOUND, dt])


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
    from aftc_jsb.plant.sim import load_profile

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
    scenario: Scenario,
    out: str | Path,
    plant: str = "both",
    bundle: ModelBundle | None = None,
    law: LawFactory | None = None,
) -> tuple[RunResult, dict[str, Path]]:
    """Run and write the outputs; a run that stops early still writes everything."""
    result = run(scenario, plant=plant, bundle=bundle, law=law)
    return result, save_run(result, out)
