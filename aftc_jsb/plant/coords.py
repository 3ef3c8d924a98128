"""The paper's deviation coordinates about a trim point, and every unit conversion to JSBSim.

``x = [dv, dalpha, dq, dtheta, dh]`` in m/s, deg, deg/s, deg, m and
``u = [de, dc, dp]`` in deg, deg, % throttle (docs/errata.md, item 9: the paper's
x(0) reads naturally in these units). ``dh`` is the height error from the
straight glide path through the trim point (not from the trim altitude); with a ship
(:mod:`aftc_jsb.carrier`) that path is the ship's stabilised glide slope, whose reference
point moves along the track with the wind over deck.
Conversion of the state to and from JSBSim properties happens only in this module; its
factors (ft, deg) are :mod:`aftc_jsb.units`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from functools import cached_property
from typing import Any

import numpy as np

from aftc_jsb.errors import AftcError
from aftc_jsb.jit import njit
from aftc_jsb.paper import STATE_LABELS, STATE_NAMES, STATE_UNITS  # noqa: F401 (re-exported)
from aftc_jsb.plant.sim import STATE_TO_IC, AircraftProfile, Simulation, load_profile
from aftc_jsb.plant.trim import TrimPoint, TrimSchedule
from aftc_jsb.units import FT_TO_M, RAD_TO_DEG

# JSBSim properties behind x, in the order the conversion reads them.
STATE_PROPERTIES: tuple[str, ...] = (
    "velocities/vt-fps",
    "aero/alpha-deg",
    "velocities/q-rad_sec",
    "attitude/theta-deg",
    "position/h-sl-ft",
    "position/distance-from-start-lat-mt",
)
# The raw vector the state transform reads: STATE_PROPERTIES in order, then AGL and time.
RAW_VT, RAW_ALPHA, RAW_Q, RAW_THETA, RAW_H, RAW_S = range(len(STATE_PROPERTIES))
RAW_AGL = len(STATE_PROPERTIES)
RAW_T = RAW_AGL + 1  # time since the trim point was restored, s (the moving path's clock)
RAW_SIZE = RAW_T + 1
# The trim-offsets vector (PaperCoordinates.offsets).
OFF_VT0, OFF_ALPHA0, OFF_THETA0, OFF_H0, OFF_TAN_GAMMA0, OFF_PATH_SPEED = range(6)
OFF_SIZE = 6
# A trim-schedule table (rows along the path, TT_X or TT_U, N_STATES): x and u offsets.
TT_X, TT_U = 0, 1
N_STATES = len(STATE_NAMES)


@njit(cache=True, inline="always")
def paper_state(raw: np.ndarray, offsets: np.ndarray, out: np.ndarray) -> None:
    """x = [dv, dalpha, dq, dtheta, dh] (m/s, deg, deg/s, deg, m; erratum 9) from JSBSim values.

    dh is the height error from the straight glide path through the trim point, whose
    reference point moves along the track at OFF_PATH_SPEED (0 without a ship).
    """
    out[0] = raw[RAW_VT] * FT_TO_M - offsets[OFF_VT0]
    out[1] = raw[RAW_ALPHA] - offsets[OFF_ALPHA0]
    out[2] = raw[RAW_Q] * RAD_TO_DEG
    out[3] = raw[RAW_THETA] - offsets[OFF_THETA0]
    s_path = raw[RAW_S] - offsets[OFF_PATH_SPEED] * raw[RAW_T]  # along track, from the path
    out[4] = raw[RAW_H] * FT_TO_M - (offsets[OFF_H0] + s_path * offsets[OFF_TAN_GAMMA0])


@njit(cache=True, inline="always")
def schedule_offsets(
    table: np.ndarray, ds: float, s: float, out_x: np.ndarray, out_u: np.ndarray
) -> None:
    """The local trim's x and u offsets at along-track distance ``s`` (linear, held at ends)."""
    last = table.shape[0] - 1
    f = min(max(s / ds, 0.0), last - 1e-6)
    i = int(f)
    w = f - i
    for c in range(out_x.shape[0]):
        out_x[c] = (1.0 - w) * table[i, TT_X, c] + w * table[i + 1, TT_X, c]
    for c in range(out_u.shape[0]):
        out_u[c] = (1.0 - w) * table[i, TT_U, c] + w * table[i + 1, TT_U, c]


def schedule_table(
    schedule: TrimSchedule | None, input_names: tuple[str, ...]
) -> tuple[float, np.ndarray]:
    """(step ds in m, table) of a trim schedule for :func:`schedule_offsets`.

    Without a schedule: ds = 0 (the frame skips the lookup) and a zero table.
    """
    m = len(input_names)
    if m > N_STATES:
        raise AftcError(f"at most {N_STATES} inputs are supported, got {m}")
    if schedule is None:
        return 0.0, np.zeros((2, 2, N_STATES))
    s = np.asarray(schedule.distance_m, dtype=float)
    table = np.zeros((len(s), 2, N_STATES))
    table[:, TT_X, 0] = schedule.dv
    table[:, TT_X, 1] = schedule.dalpha
    table[:, TT_X, 3] = schedule.dtheta
    for j, name in enumerate(input_names):
        table[:, TT_U, j] = schedule.inputs[name]
    return float(s[1] - s[0]), table


@dataclass(frozen=True)
class PaperCoordinates:
    """Trim-point offsets and scales that turn JSBSim values into the paper's x and u."""

    aircraft: str
    vt0_mps: float
    alpha0_deg: float
    theta0_deg: float
    h0_m: float
    tan_gamma0: float  # the reference path's slope (the trim's flight path without a ship)
    input_names: tuple[str, ...]
    input_units: tuple[str, ...]
    command_properties: tuple[tuple[str, ...], ...]
    command_base: tuple[tuple[float, ...], ...]
    command_per_unit: tuple[float, ...]
    position_properties: tuple[str, ...]
    position_per_unit: tuple[float, ...]
    position_trim: tuple[float, ...]
    path_speed_mps: float = 0.0  # the path's reference point's speed along the track

    @property
    def n(self) -> int:
        """Number of states."""
        return len(STATE_NAMES)

    @property
    def m(self) -> int:
        """Number of inputs."""
        return len(self.input_names)

    def units(self) -> dict[str, str]:
        """Unit of every state and input, by name."""
        return dict(
            zip(STATE_NAMES + self.input_names, STATE_UNITS + self.input_units, strict=True)
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return asdict(self)

    # --- state ---------------------------------------------------------------
    @cached_property
    def offsets(self) -> np.ndarray:
        """The trim offsets as the vector :func:`paper_state` reads (OFF_* layout)."""
        return np.array(
            [
                self.vt0_mps,
                self.alpha0_deg,
                self.theta0_deg,
                self.h0_m,
                self.tan_gamma0,
                self.path_speed_mps,
            ]
        )

    def state_from_raw(
        self, raw: np.ndarray, out: np.ndarray, t: float | None = None
    ) -> np.ndarray:
        """x into ``out`` from the raw vector (RAW_* layout), or from the STATE_PROPERTIES
        values alone with the time ``t`` since the restore (default 0)."""
        if raw.shape[0] < RAW_SIZE or t is not None:
            full = np.zeros(RAW_SIZE)
            full[: min(raw.shape[0], RAW_SIZE)] = raw[:RAW_SIZE]
            full[RAW_T] = 0.0 if t is None else t
            raw = full
        paper_state(raw, self.offsets, out)
        return out

    def initial_condition(self, x: np.ndarray) -> dict[str, float]:
        """``ic/*`` values that put the aircraft at deviation ``x`` on the glide path start."""
        x = _checked_vector(x, self.n, "x")
        vt_fps = (self.vt0_mps + x[0]) / FT_TO_M
        alpha = math.radians(self.alpha0_deg + x[1])
        return {
            "ic/u-fps": vt_fps * math.cos(alpha),
            "ic/v-fps": 0.0,
            "ic/w-fps": vt_fps * math.sin(alpha),
            "ic/q-rad_sec": math.radians(x[2]),
            "ic/theta-rad": math.radians(self.theta0_deg + x[3]),
            "ic/h-sl-ft": (self.h0_m + x[4]) / FT_TO_M,
        }

    # --- inputs --------------------------------------------------------------
    def command_values(self, u: np.ndarray) -> list[tuple[str, float]]:
        """Property values that command deviation ``u`` (trim base + u * scale)."""
        u = _checked_vector(u, self.m, "u")
        values = []
        for j in range(self.m):
            for prop, base in zip(self.command_properties[j], self.command_base[j], strict=True):
                values.append((prop, base + u[j] * self.command_per_unit[j]))
        return values

    def applied_from_positions(self, raw: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Achieved u from the position properties' values, written into ``out``."""
        for j in range(self.m):
            out[j] = raw[j] * self.position_per_unit[j] - self.position_trim[j]
        return out


def paper_coordinates(point: TrimPoint, profile: AircraftProfile | None = None) -> PaperCoordinates:
    """The deviation coordinates about ``point``."""
    profile = profile or load_profile(point.aircraft)
    if profile.name != point.aircraft:
        raise AftcError(f"trim point is for {point.aircraft}, profile is {profile.name}")
    path_gamma = point.gamma_deg if point.path_gamma_deg is None else point.path_gamma_deg
    bases = []
    for ch in profile.inputs:
        # a command property the trim set (throttle) keeps its trim value; others start at 0
        bases.append(tuple(point.controls.get(p, 0.0) for p in ch.command))
    return PaperCoordinates(
        aircraft=profile.name,
        vt0_mps=point.airspeed["vt_mps"],
        alpha0_deg=point.alpha_deg,
        theta0_deg=point.theta_deg,
        h0_m=point.state["position/h-sl-ft"] * FT_TO_M,
        tan_gamma0=math.tan(math.radians(path_gamma)),
        input_names=profile.input_names,
        input_units=tuple(ch.unit for ch in profile.inputs),
        command_properties=tuple(ch.command for ch in profile.inputs),
        command_base=tuple(bases),
        command_per_unit=tuple(ch.command_per_unit for ch in profile.inputs),
        position_properties=tuple(ch.position for ch in profile.inputs),
        position_per_unit=tuple(ch.position_per_unit for ch in profile.inputs),
        position_trim=tuple(point.positions[ch.name] for ch in profile.inputs),
        path_speed_mps=point.path_speed_mps,
    )


def set_initial_deviation(
    sim: Simulation, coords: PaperCoordinates, point: TrimPoint, x0: np.ndarray
) -> None:
    """Put a simulation restored at ``point`` physically at deviation ``x0``.

    A consistent initial condition around the trim point (velocity, alpha,
    pitch rate, attitude, height), controls and engine spools left at trim.
    """
    for name, value in point.state.items():
        sim.set(STATE_TO_IC[name], value)
    sim.set_many(point.controls)
    sim.set_many(coords.initial_condition(x0))
    sim.run_ic()
    sim.set_many(point.engines)


class PlantIO:
    """Per-frame reads and writes of x and u on a simulation, through cached nodes.

    Preallocated buffers; no allocation on the per-frame path.
    """

    def __init__(
        self, sim: Simulation, coords: PaperCoordinates, schedule: TrimSchedule | None = None
    ) -> None:
        self.sim = sim
        self.coords = coords
        self._schedule = _ScheduleTable(schedule, coords) if schedule else None
        self._input_offset = self._schedule.input_offset if self._schedule else np.zeros(coords.m)
        self._state_get = [sim.prop(p).get for p in STATE_PROPERTIES]
        self._pos_get = [sim.prop(p).get for p in coords.position_properties]
        self._cmd_set = [
            [sim.prop(p, writable=True).set for p in props] for props in coords.command_properties
        ]
        self._raw_state = np.zeros(RAW_SIZE)
        self._raw_pos = np.zeros(coords.m)

    def read_raw_state(self) -> np.ndarray:
        """The JSBSim values behind x (STATE_PROPERTIES order); a buffer reused each call."""
        raw = self._raw_state
        for i, get in enumerate(self._state_get):
            raw[i] = get()
        return raw[:RAW_AGL]

    def read_state(self, out: np.ndarray, t: float = 0.0) -> np.ndarray:
        """x into ``out`` at time ``t`` since the restore (from the local trim when a trim
        schedule is set)."""
        self.read_raw_state()
        raw = self._raw_state
        raw[RAW_T] = t
        self.coords.state_from_raw(raw, out)
        if self._schedule is not None:
            self._schedule.locate(raw[5])
            out -= self._schedule.state_offset
        return out

    def read_raw_positions(self) -> np.ndarray:
        """The JSBSim position values behind the applied u; a buffer reused each call."""
        raw = self._raw_pos
        for j, get in enumerate(self._pos_get):
            raw[j] = get()
        return raw

    def read_applied(self, out: np.ndarray) -> np.ndarray:
        """Achieved u (actuator outputs) into ``out`` (from the local trim when scheduled)."""
        self.coords.applied_from_positions(self.read_raw_positions(), out)
        if self._schedule is not None:
            out -= self._schedule.input_offset
        return out

    def write_command(self, u: np.ndarray) -> None:
        """Command deviation ``u`` (from the local trim when a trim schedule is set)."""
        c, extra = self.coords, self._input_offset
        for j, setters in enumerate(self._cmd_set):
            value = (u[j] + extra[j]) * c.command_per_unit[j]
            for setter, base in zip(setters, c.command_base[j], strict=True):
                setter(base + value)


class _ScheduleTable:
    """Lookup of a TrimSchedule by along-track distance (:func:`schedule_offsets`)."""

    def __init__(self, schedule: TrimSchedule, coords: PaperCoordinates) -> None:
        self.ds, self.table = schedule_table(schedule, coords.input_names)
        self.state_offset = np.zeros(N_STATES)
        self.input_offset = np.zeros(coords.m)

    def locate(self, s: float) -> None:
        """Set the offsets for along-track distance ``s`` (held at the ends)."""
        schedule_offsets(self.table, self.ds, s, self.state_offset, self.input_offset)


def _checked_vector(v: np.ndarray, size: int, name: str) -> np.ndarray:
    arr = np.asarray(v, dtype=float).reshape(-1)
    if arr.size != size:
        raise AftcError(f"{name} must have {size} entries, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise AftcError(f"{name} must be finite, got {arr.tolist()}")
    return arr


# --- the engines' thrust-equivalent throttle -------------------------------------------------
THROTTLE_INPUT = "dp"  # the paper's throttle input


@njit(cache=True)
def thrust_equivalent(
    n2: np.ndarray, idle: np.ndarray, span: np.ndarray, mean_sq0: float, slope: float
) -> float:
    """Throttle deviation (paper units) on the tangent at trim that gives the engines' thrust.

    JSBSim's turbine makes ``idle + mil * N2norm^2`` (FGTurbine::Run) with N2 behind the
    throttle by a rate-limited spool: the mean N2norm^2 over the engines, less its trim value
    ``mean_sq0``, over the tangent's ``slope`` (:attr:`ThrustInput.slope`), is the throttle
    the thrust responds to, exactly linear in thrust.
    """
    sq = 0.0
    for i in range(n2.shape[0]):
        r = (n2[i] - idle[i]) / span[i]
        sq += r * r
    return (sq / n2.shape[0] - mean_sq0) / slope


@dataclass(frozen=True)
class ThrustInput:
    """What :func:`thrust_equivalent` needs for one aircraft at one trim point."""

    channel: int  # index of the throttle in u
    n2_properties: tuple[str, ...]
    n2_idle: tuple[float, ...]
    n2_span: tuple[float, ...]
    n2norm0: tuple[float, ...]
    norm_per_unit: float  # throttle norm per paper unit

    @property
    def mean_sq0(self) -> float:
        """Mean N2norm^2 over the engines at trim."""
        return float(np.mean(np.square(self.n2norm0)))

    @property
    def slope(self) -> float:
        """d(mean N2norm^2) per paper unit of throttle at trim: 2 mean(N2norm0) norm/unit."""
        return 2.0 * float(np.mean(self.n2norm0)) * self.norm_per_unit

    def describe(self) -> str:
        """One line for the streams' sidecar."""
        return (
            f"u[{self.channel}] ({THROTTLE_INPUT}) is the engines' thrust-equivalent throttle: "
            "mean N2norm^2 linearised at trim (FGTurbine thrust = idle + mil N2norm^2), "
            "not the throttle lever position"
        )


def thrust_input(sim: Simulation, coords: PaperCoordinates, point: TrimPoint) -> ThrustInput | None:
    """The thrust-equivalent throttle of ``sim``'s turbines about ``point`` (None: no dp)."""
    if THROTTLE_INPUT not in coords.input_names:
        return None
    spools = sim.engine_spools()
    props = tuple(sim.engine_property(i, "n2") for i in range(len(spools)))
    missing = [p for p in props if p not in point.engines]
    if not spools or missing:
        raise AftcError(f"trim point holds no engine state {missing or 'n2'}: re-trim")
    idle = tuple(s["idle_n2"] for s in spools)
    span = tuple(s["max_n2"] - s["idle_n2"] for s in spools)
    norm0 = tuple((point.engines[p] - lo) / w for p, lo, w in zip(props, idle, span, strict=True))
    channel = coords.input_names.index(THROTTLE_INPUT)
    per_unit = sim.profile.channel(THROTTLE_INPUT).pilot_per_unit
    return ThrustInput(channel, props, idle, span, norm0, per_unit)


class ThrustReader:
    """Per-frame thrust-equivalent throttle through cached N2 nodes (no allocation)."""

    def __init__(self, sim: Simulation, spec: ThrustInput) -> None:
        self.spec = spec
        self._get = [sim.prop(p).get for p in spec.n2_properties]
        self._n2 = np.zeros(len(self._get))
        self._idle = np.array(spec.n2_idle)
        self._span = np.array(spec.n2_span)
        self._mean_sq0, self._slope = spec.mean_sq0, spec.slope

    def read(self) -> float:
        """The thrust-equivalent throttle deviation now, paper units."""
        for i, get in enumerate(self._get):
            self._n2[i] = get()
        return thrust_equivalent(self._n2, self._idle, self._span, self._mean_sq0, self._slope)
