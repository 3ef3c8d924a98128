"""The linear model with what the 6-DOF loop adds: first-order actuator lags and a frame delay.

JSBSim integrates the state before it computes forces, so a command written before ``run()``
k first moves the state at the end of ``run()`` k+1: one frame of transport delay that the
runner's linear plant does not have. :func:`lagged_plant` adds the lags to (A, B);
:func:`lagged_lqr_response` flies the result under ``u = -K x`` with the delay, the
explanation tool for the divergence that remains at small amplitude.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from aftc_jsb.errors import AftcError
from aftc_jsb.plant.linear_plant import discretize
from aftc_jsb.plant.linearize import LinearModel

# cvf actuators (aircraft/cvf/cvf.xml): first-order lags in rad/s (inf: none modelled).
ACTUATOR_LAGS: dict[str, float] = {"de": 30.0, "dc": 40.0, "dp": math.inf}


def lagged_plant(
    model: LinearModel, lags: Mapping[str, float] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Continuous (A, B) of the model with a first-order lag on each lagged input.

    ``lags`` maps input names to break frequencies in rad/s (inf or missing: no lag; default
    :data:`ACTUATOR_LAGS`). The state is x followed by one actuator position per lagged input;
    the input is still the command u.
    """
    lags = ACTUATOR_LAGS if lags is None else lags
    A, B = model.a, model.b
    n, m = B.shape
    names = model.input_names
    lagged = [j for j, name in enumerate(names) if math.isfinite(lags.get(name, math.inf))]
    na = len(lagged)
    Ac = np.zeros((n + na, n + na))
    Bc = np.zeros((n + na, m))
    Ac[:n, :n] = A
    for i, j in enumerate(lagged):
        rate = float(lags[model.input_names[j]])
        if rate <= 0:
            raise AftcError(f"actuator lag of {model.input_names[j]} must be > 0 rad/s, got {rate}")
        Ac[:n, n + i] = B[:, j]
        Ac[n + i, n + i] = -rate
        Bc[n + i, j] = rate
    for j in set(range(m)) - set(lagged):
        Bc[:n, j] = B[:, j]
    return Ac, Bc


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

    ``lags``: as in :func:`lagged_plant`; ``delay_frames`` frames pass between reading x and
    the command reaching the actuators (1 for the JSBSim loop). Returns x for ``frames``
    frames (frames, n), starting at ``x0``.
    """
    if delay_frames < 0 or frames < 1:
        raise AftcError("lagged_lqr_response: delay_frames must be >= 0 and frames >= 1")
    Ac, Bc = lagged_plant(model, lags)
    n, m = model.b.shape
    disc = discretize(Ac, Bc, dt)
    z = np.zeros(len(Ac))
    z[:n] = np.asarray(x0, dtype=float)
    pending = [np.zeros(m) for _ in range(delay_frames)]
    X = np.empty((frames, n))
    for k in range(frames):
        X[k] = z[:n]
        pending.append(-K @ z[:n])
        z = disc.Phi @ z + disc.Gamma @ pending.pop(0)
    return X
