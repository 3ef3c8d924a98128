"""The per-frame loop of both plants. Time-only terms are tabulated before it
(:mod:`aftc_jsb.loop.tables`); per frame only JSBSim property reads/writes and one compiled
call (:func:`aftc_jsb.loop.kernel.frame`) run, into preallocated arrays named in
:mod:`aftc_jsb.loop.layout`."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from aftc_jsb.loop import kernel
from aftc_jsb.loop.equations import (
    LAW_ADAPTIVE,
    LAW_EXTERNAL,
    divergence_message,
    guard_bits,
    project_estimates,
)
from aftc_jsb.loop.law import ControlLaw
from aftc_jsb.loop.layout import (
    CI_LAG,
    CI_MAX,
    CI_MIN,
    CI_RATE,
    EST_DIVERGED,
    EST_K4,
    EST_K5,
    EST_NORM,
    FLAG_LINEAR,
    FLAG_SHIP,
    FLAG_SIX,
    FT_HI,
    FT_LO,
    FT_RHO,
    FT_SIGMA,
    FT_UD,
    IO_CMD,
    IO_DIST,
    IO_POS,
    IO_RAW,
    IO_ROWS,
    IO_WIDTH,
    LINEAR_LIMIT,
    N_WORK,
    P_ACTUATORS,
    P_BOUND,
    P_CMD_PATH,
    P_DELAY,
    P_DS,
    P_DT,
    P_EPS,
    P_GUARDS,
    P_INTEGRAL,
    P_LIMITS,
    P_N_INTEGRAL,
    P_OFFSETS,
    P_R4,
    P_R5,
    P_SIZE,
    P_TERRAIN_FT,
    PLANT_LINEAR,
    PLANT_SIX,
    TAB_CBAR,
    TAB_GAMMA,
    W_EST,
    W_ROWS,
    W_U,
    W_X,
    check_inputs,
)
from aftc_jsb.loop.outputs import RunLog
from aftc_jsb.loop.rungs import (
    SAMPLED,
    check_rate,
    linear_rung_flags,
    same_rate,
    trim_at_rate,
)
from aftc_jsb.loop.schedule import Schedule
from aftc_jsb.loop.ship import ShipInLoop, Trajectory
from aftc_jsb.loop.sixdof import SixDofPlant, deviation_limits, input_constants
from aftc_jsb.loop.tables import (
    emulate_jsbsim_faults,
    fault_tables,
    jsbsim_fault_overrides,
    law_tables,
)
from aftc_jsb.loop.user_law import law_raised, output_failure
from aftc_jsb.loop.wall_clock import WallClock, WallClockExpired
from aftc_jsb.plant.actuators import read_actuators
from aftc_jsb.plant.coords import (
    N_STATES,
    OFF_SIZE,
    RAW_AGL,
    RAW_ALPHA,
    RAW_H,
    RAW_T,
    STATE_NAMES,
    PaperCoordinates,
    paper_coordinates,
    schedule_table,
)
from aftc_jsb.plant.envelope import (
    LIM_SIZE,
    STOP_DECK,
    STOP_DIVERGED,
    STOP_GROUND_CONTACT,
    STOP_NONE,
    STOP_STATE_DIVERGED,
    Envelope,
    stop_message,
)
from aftc_jsb.plant.linear_plant import discretize
from aftc_jsb.plant.linearize import LinearModel
from aftc_jsb.plant.trim import TrimPoint, restore
from aftc_jsb.scenario.expression import pack_program
from aftc_jsb.scenario.parse import Scenario

GEAR_CHECK_AGL_FT = 30.0  # weight-on-wheels is read only below this height
ExternalLaws = dict[str, ControlLaw]


class ClosedLoop:
    """Both plants, frame by frame, until the end or until both stop."""

    def __init__(
        self,
        scenario: Scenario,
        point: TrimPoint,
        model: LinearModel,
        schedule: Schedule | None,
        plants: tuple[str, ...],
        envelope: Envelope,
        external: Callable[[], ExternalLaws] | None = None,
        rate_hz: float | None = None,
        linear_rung: str = SAMPLED,
        c_bar: tuple[float, ...] | None = None,
        track: bool = False,
    ) -> None:
        self.scenario, self.plants, self.envelope = scenario, plants, envelope
        self.linear_rung = linear_rung
        self.actuators_on, self.delay_on = linear_rung_flags(linear_rung)
        self.info: dict[str, object] = {}  # what the run used (filled by the runner)
        self.m = m = len(scenario.input_names)
        check_inputs(m)
        self.rate_hz = check_rate(rate_hz) if rate_hz is not None else 1.0 / point.dt
        same = rate_hz is None or same_rate(point.dt, self.rate_hz)
        self.dt = point.dt if same else 1.0 / self.rate_hz
        self.frames = int(round(scenario.duration_s / self.dt))
        self.q = len(scenario.law.integral)  # integrator states z of the law (0: the paper's)
        self.log = RunLog(self.frames, m, scenario.input_names, self.dt, scenario.law.integral)
        self.terminations = {p: "completed" for p in plants}
        self.alive = {p: True for p in plants}
        self.faults = fault_tables(scenario, self.log.t, self.dt)
        self.log.fault_table[:] = self.faults.FT[FT_RHO : FT_UD + 1]
        self.law = law_tables(scenario, schedule, self.log.t, m, c_bar)
        self.external = external() if external else None
        self.kind = LAW_EXTERNAL if self.external else self.law.kind
        self.clock = WallClock(scenario.timeout_s)  # the run's wall-clock limit, if any
        kernel.warm_up(m)
        point_at_rate = trim_at_rate(point, self.rate_hz) if "6dof" in plants else point
        self.six = SixDofPlant(point_at_rate, scenario, envelope) if "6dof" in plants else None
        self.ship = (
            ShipInLoop(scenario.ship, self.six.sim, point_at_rate, self.frames)
            if self.six is not None and scenario.ship is not None
            else None
        )
        if self.ship is not None:  # the air wake's wind goes out with the commands
            self.six.writes = self.six.writes + self.ship.wind_writes()
        self.track = Trajectory(self.six.sim, self.frames) if self.six and track else None
        self.log.carrier = self.ship.CL if self.ship else None
        self.log.trajectory = self.track.TR if self.track else None
        coords = self.six.coords if self.six else paper_coordinates(point)
        self.position_trim = np.array(coords.position_trim)
        self.ref = scenario.faults.reference_deviation(coords.position_trim)
        sim = self.six.sim if self.six else restore(point)
        self.limits = deviation_limits(sim, coords.position_trim)
        self.actuators = read_actuators(sim, coords.position_trim)
        self.overrides = jsbsim_fault_overrides(scenario, sim, self.position_trim, self.ref)
        self.FT_lin = emulate_jsbsim_faults(self.faults, self.overrides, self.log.t)
        self.position_scale = np.array(coords.position_per_unit)
        self.layer_on = self.six is not None and not self.six.layer.on_command_path
        self.six_on, self.lin_on = "6dof" in plants, "linear" in plants
        self._x_prev = np.zeros((2, N_STATES))  # x at each plant's last external compute
        self._pack(scenario, model, coords)

    # ------------------------------------------------------------------ set-up

    def _pack(self, scenario: Scenario, model: LinearModel, coords: PaperCoordinates) -> None:
        """The packed arrays the frame kernel takes (layout.py), and views into them."""
        six, m = self.six, self.m
        self.FT = np.ascontiguousarray(np.stack([self.faults.FT, self.FT_lin]))
        self.P = self._parameters(coords)
        self.CI = input_constants(coords, self.ref)
        for j, act in enumerate(self.actuators):
            self.CI[CI_LAG, j], self.CI[CI_RATE, j] = act.lag_rad_s, act.rate_limit
            self.CI[CI_MIN, j], self.CI[CI_MAX, j] = act.min_dev, act.max_dev
        self.IO = np.zeros((IO_ROWS, IO_WIDTH))
        self.raw_view = self.IO[IO_RAW, :RAW_AGL]  # the STATE_PROPERTIES values
        self.pos = self.IO[IO_POS, :m]
        rows = (
            IO_DIST + 1
            if any(j >= IO_WIDTH for _, _, j in (six.writes if six else []))
            else IO_CMD + 1
        )
        self.commands = self.IO[IO_CMD:rows].reshape(-1)  # a view: the writes' source
        ds, self.TT = schedule_table(six.schedule if six else None, scenario.input_names)
        self.P[P_DS] = ds
        self.W = np.zeros((2, W_ROWS, N_WORK))
        self.lin_est = self.W[PLANT_LINEAR, W_EST]
        adaptive = self.law.kind == LAW_ADAPTIVE  # other laws have no estimates to log
        k4, k5 = (scenario.law.k4_hat0, scenario.law.k5_hat0) if adaptive else (math.nan,) * 2
        if adaptive and "projection" in scenario.law.guards:  # the guard starts inside its set
            gam = self.law.gam
            k4, k5 = project_estimates(
                k4, k5, gam[TAB_GAMMA, 0], gam[TAB_CBAR, 0], scenario.law.r4, scenario.law.r5
            )
        for p in (PLANT_SIX, PLANT_LINEAR):
            self.W[p, W_X, :N_STATES] = scenario.x0  # z = 0
            self.W[p, W_EST, EST_K4], self.W[p, W_EST, EST_K5] = k4, k5
        disc = discretize(model.a, model.b, self.dt)
        self.PG = np.ascontiguousarray(np.hstack([disc.Phi, disc.Gamma]))
        self.G = pack_program(tuple(g.source for g in scenario.disturbance.G))
        self.args = (
            self.law.M_tab, self.law.seg, self.law.gam, self.FT, self.P, self.CI, self.IO,
            self.TT, self.W, self.log.LL, self.PG, self.G,
        )  # fmt: skip
        ship_arrays = (self.ship.SV, self.ship.TB) if self.ship else kernel.NO_SHIP
        self.frame_args = (*self.args, *ship_arrays)
        self.ship_flag = FLAG_SHIP if self.ship else 0
        self._kernel = kernel.frame
        changed = set(np.flatnonzero(self.faults.changed).tolist())
        self.layer_frames = changed | self.faults.malfunction_frames if self.layer_on else set()

    def _parameters(self, coords: PaperCoordinates) -> np.ndarray:
        """The parameter vector P (P_* layout)."""
        law = self.scenario.law
        P = np.zeros(P_SIZE)
        P[P_OFFSETS : P_OFFSETS + OFF_SIZE] = coords.offsets
        P[P_LIMITS : P_LIMITS + LIM_SIZE] = self.envelope.limits()
        P[P_CMD_PATH] = 1.0 if (self.six and self.six.layer.on_command_path) else 0.0
        P[P_EPS], P[P_R4], P[P_R5], P[P_BOUND] = law.eps, law.r4, law.r5, law.bound
        P[P_DT] = self.dt
        P[P_TERRAIN_FT] = self.six.terrain_ft if self.six else 0.0
        P[P_ACTUATORS] = 1.0 if self.actuators_on else 0.0
        P[P_DELAY] = 1.0 if self.delay_on else 0.0
        P[P_GUARDS] = guard_bits(law.guards)
        P[P_N_INTEGRAL] = self.q
        for r, state in enumerate(law.integral):
            P[P_INTEGRAL + r] = STATE_NAMES.index(state)
        return P

    def injection_note(self) -> str:
        """Where the faults were injected."""
        if self.six is None:
            return "linear plant only"
        if self.six.layer.on_command_path:
            return "command path (aircraft has no FCS fault layer)"
        return "FCS fault layer (before each actuator)"

    # ------------------------------------------------------------------ the loop

    def run(self) -> int:
        """Every frame until the end, until both plants stop, or until the wall-clock limit
        (the scenario's ``timeout_s``) passes; returns frames logged."""
        with self.clock.running(alarm=self.external is not None):
            count = self._frames()
        if self.six_on and count > 0:  # the last frame's log and estimates
            self._read_positions()
            self._six_after(count - 1)
        if self.limits is not None:
            lo = np.maximum(self.limits[0], self.FT_lin[FT_LO])
            hi = np.minimum(self.limits[1], self.FT_lin[FT_HI])
            self.log.mark_saturation(lo, hi, self.position_trim, self.position_scale)
        return count

    def _frames(self) -> int:
        """The frame loop; an interrupt or the wall-clock limit ends the plants still flying
        at frame k (it is not logged); returns frames logged."""
        k, count = 0, self.frames
        step = self._frame_external if self.external else self._frame
        clock = self.clock
        timed = clock.limit_s is not None
        try:
            for k in range(self.frames):
                if timed and clock.passed():
                    self._end_flying(clock.termination(k * self.dt))
                    return k
                if not step(k):
                    count = k + 1
                    break
        except KeyboardInterrupt:
            self._end_flying(f"interrupted at t = {k * self.dt:.3f} s")
            return k
        except WallClockExpired:
            self._end_flying(clock.termination(k * self.dt))
            return k
        return count

    def _end_flying(self, termination: str) -> None:
        """``termination`` for every plant still flying (they keep their last frames' log)."""
        for p in self.plants:
            if self.alive[p]:
                self.terminations[p] = termination

    def _read_positions(self) -> None:
        self.pos[:] = [get() for get in self.six.pos_get]

    def _read_state(self) -> list[float]:
        values = [get() for get in self.six.raw_get]
        self.raw_view[:] = values
        return values

    def _six_after(self, k: int) -> None:
        """Log frame k of the 6-DOF and advance its estimates (its step has run)."""
        kernel.six_after(
            k, self.kind, self.law.gam[TAB_GAMMA, k], self.law.gam[TAB_CBAR, k], self.P,
            self.CI, self.FT[PLANT_SIX], self.pos,
            self.W[PLANT_SIX], self.log.LL[PLANT_SIX],
        )  # fmt: skip

    def _frame(self, k: int) -> bool:
        """One frame of both plants; False once neither flies."""
        six_on = self.six_on
        if six_on:
            six = self.six
            raw = [get() for get in six.raw_get]
            self.raw_view[:] = raw
            if k > 0:
                self.pos[:] = [get() for get in six.pos_get]
            if self.track is not None:
                self.track.read(k)
            if self._ground_contact(raw):
                if k > 0:
                    self._six_after(k - 1)
                self._stop("6dof", STOP_GROUND_CONTACT, k)
                six_on = False
        flags = (FLAG_SIX | self.ship_flag if six_on else 0) | (FLAG_LINEAR if self.lin_on else 0)
        code, big = self._kernel(k, flags, self.kind, *self.frame_args)
        if code != STOP_NONE:
            self._stop("6dof", code, k)
        elif six_on:
            self._write_and_step(k)
        if self.lin_on and (big > LINEAR_LIMIT or self.lin_est[EST_DIVERGED]):
            self._stop(
                "linear", STOP_STATE_DIVERGED if big > LINEAR_LIMIT else STOP_DIVERGED, k + 1
            )
        return self.six_on or self.lin_on

    def _ground_contact(self, raw: list[float]) -> bool:
        """Weight on wheels, read only near the ground (``raw``: the state values)."""
        return raw[RAW_H] - self.six.terrain_ft < GEAR_CHECK_AGL_FT and self.six.ground_contact()

    def _write_and_step(self, k: int) -> None:
        """The 6-DOF's side of frame k after the kernel: fault layer (on the frames it
        changes), command and disturbance properties, gust start, JSBSim's step."""
        six = self.six
        if k in self.layer_frames:
            self._six_fault_layer(k)
        values = self.commands.tolist()
        for setter, base, j in six.writes:
            setter(base + values[j])
        if k == six.gust_frame:
            six.sim.set_many(six.gust_settings)
        six.step()

    def _frame_external(self, k: int) -> bool:
        """One frame with a Python ControlLaw per plant (the slow path of ``run(law=...)``)."""
        t = k * self.dt
        six_on = self.six_on and self._external_six(k, t)
        lin_on = self.lin_on and self._external_compute("linear", PLANT_LINEAR, t)
        flags = (FLAG_SIX if six_on else 0) | (FLAG_LINEAR if lin_on else 0)
        big = kernel.frame_external(k, flags, *self.args)
        if six_on:
            self._write_and_step(k)
        if lin_on:
            diverged = self._external_advance("linear", PLANT_LINEAR, t)  # None: it failed
            if diverged is not None and (big > LINEAR_LIMIT or diverged):
                code = STOP_STATE_DIVERGED if big > LINEAR_LIMIT else STOP_DIVERGED
                self._stop("linear", code, k + 1)
        return self.six_on or self.lin_on

    def _external_six(self, k: int, t: float) -> bool:
        """The 6-DOF's part of an external-law frame before the kernel; False if it stops."""
        raw = self._read_state()
        self.IO[IO_RAW, RAW_AGL] = raw[RAW_H] - self.six.terrain_ft
        self.IO[IO_RAW, RAW_T] = t
        diverged: bool | None = False
        if k > 0:
            self._read_positions()
            self._six_after(k - 1)
            diverged = self._external_advance("6dof", PLANT_SIX, (k - 1) * self.dt)
            if diverged is None:
                return False
        if self.track is not None:
            self.track.read(k)
        code = STOP_NONE
        if self.ship is not None and self.ship.frame(k, t, self.dt, self.IO):
            code = STOP_DECK  # the kernel path does this inside the compiled frame
        elif self._ground_contact(raw):
            code = STOP_GROUND_CONTACT
        if code == STOP_NONE:
            code = kernel.six_state(self.IO[IO_RAW], self.P, self.TT, self.W[PLANT_SIX])
        if code == STOP_NONE and diverged:
            code = STOP_DIVERGED
        if code != STOP_NONE:
            self._stop("6dof", code, k)
            return False
        return self._external_compute("6dof", PLANT_SIX, t)

    def _external_compute(self, plant: str, p: int, t: float) -> bool:
        """The Python law's u and estimates into plant p's work rows; False (the plant has
        stopped, its termination naming why) if the law raised or gave no finite u.

        A raise of any exception but KeyboardInterrupt (an interrupt) and WallClockExpired
        (the wall-clock limit) is the law's failure; those two go on up and end the run."""
        law, S = self.external[plant], self.W[p]
        x, u = self._x_prev[p], S[W_U, : self.m]
        x[:] = S[W_X, :N_STATES]
        u.fill(math.nan)  # what the law leaves unwritten shows as non-finite
        clock = self.clock
        clock.enter()
        try:
            ret = law.compute(t, x, u)
            if self.q:  # the law's own integrals, for the log
                S[W_X, N_STATES : N_STATES + self.q] = getattr(law, "z", np.nan)
            S[W_EST, EST_K4], S[W_EST, EST_K5] = law.k4_hat, law.k5_hat
            S[W_EST, EST_NORM] = getattr(law, "norm_RKx", math.nan)
        except (Exception, SystemExit) as exc:
            failure: str | None = law_raised(exc, t)
        else:
            ok = ret is u and all(map(math.isfinite, u.tolist()))
            failure = None if ok else output_failure(ret, u, t)
        finally:
            clock.leave()
        if failure is not None:
            self._end(plant, failure)
        return failure is None

    def _external_advance(self, plant: str, p: int, t: float) -> bool | None:
        """The Python law's ``advance`` over [t, t + dt); whether it has diverged, or None
        (the plant has stopped, its termination naming why) if it raised."""
        law = self.external[plant]
        clock = self.clock
        clock.enter()
        try:
            law.advance(t, self._x_prev[p], self.dt)
            return bool(law.diverged)
        except (Exception, SystemExit) as exc:
            self._end(plant, law_raised(exc, t))
            return None
        finally:
            clock.leave()

    # ------------------------------------------------------------------ stops

    def _stop(self, plant: str, code: int, k: int) -> None:
        """Stop ``plant`` at frame k with the one message for ``code``."""
        self._end(plant, f"{self._reason(plant, code)} at t = {k * self.dt:.3f} s")

    def _end(self, plant: str, termination: str) -> None:
        """``plant`` stops flying, with ``termination``."""
        self.alive[plant] = False
        self.six_on = self.alive.get("6dof", False)
        self.lin_on = self.alive.get("linear", False)
        self.terminations[plant] = termination

    def _reason(self, plant: str, code: int) -> str:
        p = PLANT_SIX if plant == "6dof" else PLANT_LINEAR
        if code == STOP_DIVERGED:
            if self.external:
                return _divergence_words(self.external[plant])
            est = self.W[p, W_EST]
            return divergence_message(est[EST_K4], est[EST_K5], self.P[P_BOUND])
        raw = self.IO[IO_RAW]
        return stop_message(code, self.W[p, W_X], raw[RAW_ALPHA], raw[RAW_AGL], self.envelope)

    def _six_fault_layer(self, k: int) -> None:
        """eq. 17 parameters and JSBSim malfunctions into the FCS, on the frames they change."""
        layer, FT = self.six.layer, self.faults.FT
        if self.faults.changed[k]:
            layer.write(k * self.dt, FT[FT_RHO, k], FT[FT_SIGMA, k], FT[FT_UD, k])
        if k in self.faults.malfunction_frames:
            layer.switch_malfunctions(k * self.dt)


def _divergence_words(law: ControlLaw) -> str:
    """Why a Python law diverged: its ``reason``, else its estimates against its bound."""
    try:
        return law.reason or divergence_message(law.k4_hat, law.k5_hat, law_bound(law))
    except Exception as exc:  # the user's reason itself fails: say so, do not lose the run
        return f"law diverged (its reason raised {type(exc).__name__})"


def law_bound(law: ControlLaw) -> float:
    """A law's overflow bound (infinite for laws without estimates)."""
    return float(getattr(law, "bound", math.inf))
