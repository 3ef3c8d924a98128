"""Linearisation at the trim point: our central-difference Jacobian in paper coordinates.

JSBSim's ``FGLinearization`` has no lift-control input and freezes dt, so the
Jacobian is our own: each column perturbs one state (through a consistent
initial condition) or one applied input position (actuators pinned, engine
spools at their steady state) and reads JSBSim's state derivatives. The
``B`` columns are with respect to the *applied* positions, the signal the
learner sees (actuator lag is left out of the model, as in the paper's (15)).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from aftc_jsb.atomic import write_json_atomic
from aftc_jsb.errors import AftcError
from aftc_jsb.paper import UNITS
from aftc_jsb.plant.coords import (
    STATE_NAMES,
    STATE_TO_IC,
    PaperCoordinates,
    paper_coordinates,
)
from aftc_jsb.plant.sim import Simulation
from aftc_jsb.plant.trim import TrimPoint, restore
from aftc_jsb.units import FT_TO_M, RAD_TO_DEG

if TYPE_CHECKING:
    import control

STATE_STEPS: tuple[float, ...] = (0.3, 0.2, 0.2, 0.2, 1.0)  # m/s, deg, deg/s, deg, m
INPUT_STEPS: dict[str, float] = {"de": 0.25, "dc": 0.5, "dp": 1.0}  # deg, deg, %
FIXED_POINT_PASSES = 3  # run_ic passes so alpha-dot terms see their own derivatives


@dataclass(frozen=True)
class LinearModel:
    """``x' = A x + B u`` in paper coordinates about a trim point (paper eq. 15)."""

    A: list[list[float]]
    B: list[list[float]]
    state_names: list[str]
    input_names: list[str]
    units: dict[str, str]
    method: str
    trim_point: dict[str, Any]
    details: dict[str, Any] = field(default_factory=dict)

    @property
    def a(self) -> np.ndarray:
        """A as an array."""
        return np.array(self.A, dtype=float)

    @property
    def b(self) -> np.ndarray:
        """B as an array."""
        return np.array(self.B, dtype=float)

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of A."""
        return np.linalg.eigvals(self.a)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return asdict(self)

    def save_json(self, path: str | Path) -> Path:
        """Write atomically as ``linear_model*.json``."""
        return write_json_atomic(path, self.to_dict())

    @classmethod
    def load_json(cls, path: str | Path) -> LinearModel:
        """Read a model written by :meth:`save_json`."""
        try:
            raw = json.loads(Path(path).read_text(encoding="utf-8"))
            return cls(**raw)
        except (OSError, json.JSONDecodeError, TypeError) as exc:
            raise AftcError(f"cannot read linear model {path}: {exc}") from None

    def to_statespace(self) -> control.StateSpace:
        """The model as a continuous ``control.StateSpace`` (y = x: C = I, D = 0), named."""
        import control  # a heavy import, only when asked for

        n, m = len(self.state_names), len(self.input_names)
        return control.ss(
            self.a,
            self.b,
            np.eye(n),
            np.zeros((n, m)),
            inputs=list(self.input_names),
            outputs=list(self.state_names),
            states=list(self.state_names),
        )

    @classmethod
    def from_statespace(
        cls,
        sys: control.StateSpace,
        *,
        method: str = "python-control StateSpace",
        trim_point: dict[str, Any] | None = None,
        units: dict[str, str] | None = None,
        details: dict[str, Any] | None = None,
    ) -> LinearModel:
        """A model from a continuous full-state ``StateSpace`` (C = I, D = 0), names kept.

        ``units`` defaults to the paper's units of the names it knows.
        """
        if sys.isdtime(strict=True):
            raise AftcError(f"from_statespace: needs a continuous system, got dt = {sys.dt}")
        A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
        n = A.shape[0]
        if C.shape != (n, n) or not np.allclose(C, np.eye(n)) or np.any(D != 0):
            raise AftcError("from_statespace: the outputs must be the states (C = I, D = 0)")
        states, inputs = list(sys.state_labels), list(sys.input_labels)
        if units is None:
            units = {k: UNITS[k] for k in states + inputs if k in UNITS}
        return cls(
            A=A.tolist(),
            B=B.tolist(),
            state_names=states,
            input_names=inputs,
            units=dict(units),
            method=method,
            trim_point=dict(trim_point or {}),
            details=dict(details or {}),
        )


class _Evaluator:
    """Evaluates x' = f(x, u) on a restored simulation by pinning state and positions."""

    def __init__(self, point: TrimPoint, coords: PaperCoordinates, height: str) -> None:
        self.point = point
        self.coords = coords
        self.height = height
        self.sim: Simulation = restore(point)
        self.profile = self.sim.profile
        self._saved_limits = {
            p: self.sim.get(p) for ch in self.profile.inputs for p in ch.limits[:2]
        }

    def xdot(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """State derivative in paper units at deviation (x, u)."""
        sim = self.sim
        for name, value in self.point.state.items():
            sim.set(STATE_TO_IC[name], value)
        sim.set_many(self.point.controls)
        sim.set_many(self.coords.initial_condition(x))
        self._pin_inputs(u)
        sim.run_ic()
        sim.settle_engine_spools()
        for _ in range(FIXED_POINT_PASSES):
            sim.run_ic()
        return self._derivatives()

    def _pin_inputs(self, u: np.ndarray) -> None:
        for j, ch in enumerate(self.profile.inputs):
            position = (self.coords.position_trim[j] + u[j]) / ch.position_per_unit
            if len(ch.limits) >= 2:  # an actuator with property limits: pin its output
                self.sim.set(ch.limits[0], position)
                self.sim.set(ch.limits[1], position)
            for prop, value in self.coords.command_values(_unit(self.coords.m, j, u[j])):
                if prop in ch.command:
                    self.sim.set(prop, value)

    def _derivatives(self) -> np.ndarray:
        g = self.sim.get
        u, v, w = g("velocities/u-fps"), g("velocities/v-fps"), g("velocities/w-fps")
        udot, vdot, wdot = (
            g("accelerations/udot-ft_sec2"),
            g("accelerations/vdot-ft_sec2"),
            g("accelerations/wdot-ft_sec2"),
        )
        vt = math.sqrt(u * u + v * v + w * w)
        hdot = g("velocities/h-dot-fps") * FT_TO_M
        if self.height == "glide_path":
            ground = g("velocities/v-north-fps") * FT_TO_M - self.coords.path_speed_mps
            hdot -= self.coords.tan_gamma0 * ground  # the rate along the (moving) path
        phi = g("attitude/phi-rad")
        q, r = g("velocities/q-rad_sec"), g("velocities/r-rad_sec")
        return np.array(
            [
                (u * udot + v * vdot + w * wdot) / vt * FT_TO_M,
                (u * wdot - w * udot) / (u * u + w * w) * RAD_TO_DEG,
                g("accelerations/qdot-rad_sec2") * RAD_TO_DEG,
                (q * math.cos(phi) - r * math.sin(phi)) * RAD_TO_DEG,
                hdot,
            ]
        )

    def close(self) -> None:
        """Put the actuator limits back."""
        self.sim.set_many(self._saved_limits)


def _unit(m: int, j: int, value: float) -> np.ndarray:
    u = np.zeros(m)
    u[j] = value
    return u


def jacobian(
    point: TrimPoint,
    height: str = "glide_path",
    state_steps: tuple[float, ...] = STATE_STEPS,
    input_steps: dict[str, float] | None = None,
) -> LinearModel:
    """Central-difference A and B at ``point`` in paper coordinates."""
    if height not in ("glide_path", "altitude"):
        raise AftcError(f"height must be 'glide_path' or 'altitude', not {height!r}")
    coords = paper_coordinates(point)
    steps = {**INPUT_STEPS, **(input_steps or {})}
    ev = _Evaluator(point, coords, height)
    n, m = coords.n, coords.m
    A, B = np.zeros((n, n)), np.zeros((n, m))
    try:
        zero_x, zero_u = np.zeros(n), np.zeros(m)
        for i in range(n):
            dx = _unit(n, i, state_steps[i])
            A[:, i] = (ev.xdot(dx, zero_u) - ev.xdot(-dx, zero_u)) / (2 * state_steps[i])
        for j, name in enumerate(coords.input_names):
            du = _unit(m, j, steps[name])
            B[:, j] = (ev.xdot(zero_x, du) - ev.xdot(zero_x, -du)) / (2 * steps[name])
        residual = ev.xdot(zero_x, zero_u)
    finally:
        ev.close()
    return LinearModel(
        A=A.tolist(),
        B=B.tolist(),
        state_names=list(STATE_NAMES),
        input_names=list(coords.input_names),
        units=coords.units(),
        method=f"jacobian (central differences, height from the {height.replace('_', ' ')})",
        trim_point=point.to_dict(),
        details={
            "state_steps": list(state_steps),
            "input_steps": {k: steps[k] for k in coords.input_names},
            "xdot_at_trim": residual.tolist(),
            "inputs_are": "applied positions (actuator outputs; engine spools at steady state)",
        },
    )


# FGLinearization's state and input names mapped to ours, with the unit factor to paper units.
_JSB_STATES = {
    "Vt": ("dv", FT_TO_M),
    "Alpha": ("dalpha", RAD_TO_DEG),
    "Q": ("dq", RAD_TO_DEG),
    "Theta": ("dtheta", RAD_TO_DEG),
    "Alt": ("dh", FT_TO_M),
}
_JSB_INPUTS = {"DeCmd": "de", "ThtlCmd": "dp"}


def jsbsim_reference(point: TrimPoint) -> LinearModel:
    """JSBSim's ``FGLinearization`` at ``point``, reduced to our states and shared inputs."""
    sim = restore(point)
    coords = paper_coordinates(point, sim.profile)
    raw = sim.jsbsim_linearization()
    A_full, B_full = np.array(raw["A"]), np.array(raw["B"])
    rows = [raw["x_names"].index(k) for k in _JSB_STATES]
    scale = np.array([f for _, f in _JSB_STATES.values()])
    A = scale[:, None] * A_full[np.ix_(rows, rows)] / scale[None, :]
    names, cols = [], []
    for jsb_name, ours in _JSB_INPUTS.items():
        if ours in coords.input_names:
            names.append(ours)
            cols.append(raw["u_names"].index(jsb_name))
    per_unit = [sim.profile.channel(k).pilot_per_unit for k in names]
    B = scale[:, None] * B_full[np.ix_(rows, cols)] * np.array(per_unit)[None, :]
    units = {k: v for k, v in coords.units().items() if k in STATE_NAMES or k in names}
    return LinearModel(
        A=A.tolist(),
        B=B.tolist(),
        state_names=list(STATE_NAMES),
        input_names=names,
        units=units,
        method="jsbsim FGLinearization (height = altitude)",
        trim_point=point.to_dict(),
        details={"jsbsim_states": list(_JSB_STATES), "jsbsim_inputs": list(_JSB_INPUTS)},
    )
