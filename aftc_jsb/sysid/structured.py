"""Structured identification: known kinematic rows imposed, only the dynamic rows fitted.

In the paper's coordinates ``x = [dv, dalpha, dq, dtheta, dh]`` (m/s, deg, deg/s, deg, m) two
rows of (8)-(10) are kinematics, not aerodynamics:

* ``dtheta' = dq`` exactly (wings level);
* ``dh' = (V0 / cos gamma0) (dtheta - dalpha) pi/180``: the height error from the straight glide
  path through the trim point, ``h' - tan(gamma0) x_north'``, linearised about the path
  (``V sin gamma - tan gamma0 V cos gamma``; its dv coefficient ``sin gamma0 - tan gamma0 cos
  gamma0`` vanishes). The Jacobian of :mod:`aftc_jsb.plant.linearize` has the same rows.

Two fits. :func:`identify_through_integrators` (the default for 6-DOF streams) regresses the
dynamic rows of the continuous model through JSBSim's own integration rules
(:mod:`aftc_jsb.sysid.integration`): linear least squares, exact for a linear ``f``, with the
ordinary least-squares covariance. :func:`identify_structured` (for streams that are a
zero-order hold of a continuous model, such as the linear rungs and synthetic data) fits the
exact zero-order-hold one-step prediction ``x_{k+1} = Phi x_k + Gamma u_k + c_d``
with ``[[A, B, c], 0] = expm-generator``, solved by Gauss-Newton over the free (dynamic) rows
only, started from the unstructured ``discrete-log`` fit; the imposed rows stay exact.
Parameter confidence intervals come from the least-squares covariance ``s^2 (J^T J)^-1``
(white one-step residuals assumed: with model error they are optimistic).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sla

from aftc_jsb.errors import AftcError
from aftc_jsb.paper import Channels
from aftc_jsb.sysid.identify import (
    IdentifiedModel,
    _fit_stats,
    identify,
    residual_stats,
    same_episode,
)
from aftc_jsb.sysid.integration import IntegratorScheme, scheme_one_step, scheme_regressors
from aftc_jsb.sysid.modes import sorted_eigenvalues

DYNAMIC_ROWS = (0, 1, 2)  # dv, dalpha, dq: fitted
THETA_ROW, H_ROW = 3, 4  # imposed
Z95 = 1.959963984540054
MAX_ITER = 20
STEP_TOL = 1e-13


def kinematic_rows(
    vt0_mps: float,
    gamma0_deg: float,
    n: int = 5,
    m: int = 3,
    path_gamma_deg: float | None = None,
) -> dict[int, Any]:
    """Imposed rows {index: (A row, B row)}: dtheta' = dq and the glide-path dh' (module doc).

    dh' = V sin(gamma) - tan(gamma_p) V cos(gamma) (+ the path's own speed, a constant)
    linearised at (V0, gamma0), gamma = theta - alpha; gamma_p = gamma0 unless the path is
    another one (a ship's glide slope), where dh' also depends on dv.
    """
    if n != 5:
        raise AftcError(f"kinematic rows are for the paper's 5 states, got n = {n}")
    a_theta = np.zeros(n)
    a_theta[2] = 1.0
    g0 = math.radians(gamma0_deg)
    tan_p = math.tan(math.radians(gamma0_deg if path_gamma_deg is None else path_gamma_deg))
    # deg -> rad as (. * pi) / 180, not * units.DEG_TO_RAD (another rounding): the bits the
    # shipped bundles were identified with
    g = vt0_mps * (math.cos(g0) + tan_p * math.sin(g0)) * math.pi / 180.0
    a_h = np.zeros(n)
    a_h[0] = math.sin(g0) - tan_p * math.cos(g0)
    a_h[1], a_h[3] = -g, g
    return {THETA_ROW: (a_theta, np.zeros(m)), H_ROW: (a_h, np.zeros(m))}


@dataclass(frozen=True, eq=False)
class StructuredFit:
    """A structured identification: the model, its excitation and its parameter uncertainty."""

    model: IdentifiedModel
    imposed_rows: tuple[int, ...]
    std: np.ndarray  # (n, n + m + 1) 1-sigma of [A B c]; 0 on imposed entries
    cov: np.ndarray  # covariance of the free entries, in np.argwhere(free) order
    free: np.ndarray  # (n, n + m + 1) bool: fitted entries of [A B c]
    iterations: int
    input_energy: dict[str, float] = field(default_factory=dict)
    input_rms: dict[str, float] = field(default_factory=dict)

    def intervals(self) -> dict[str, list[float]]:
        """95 % confidence half-widths of the fitted entries, keyed 'A[dv,dalpha]' etc."""
        md = self.model
        cols = [*md.state_names, *md.input_names, "1"]
        out = {}
        for i in range(md.n):
            if i in self.imposed_rows:
                continue
            for j, col in enumerate(cols):
                kind = "A" if j < md.n else ("B" if j < md.n + md.m else "c")
                value = np.hstack([md.A, md.B, md.c[:, None]])[i, j]
                out[f"{kind}[{md.state_names[i]},{col}]"] = [
                    float(value),
                    float(Z95 * self.std[i, j]),
                ]
        return out

    def eigenvalue_intervals(self) -> list[dict[str, float]]:
        """Eigenvalues of A with 95 % half-widths of Re and Im (first-order perturbation)."""
        A = np.asarray(self.model.A)
        lam, V = np.linalg.eig(A)
        W = np.linalg.inv(V)  # rows: left eigenvectors with W V = I
        idx = np.argwhere(self.free)
        out = []
        for k in np.lexsort((-lam.imag, -np.abs(lam))):
            grad = np.array(
                [W[k, i] * V[j, k] if j < A.shape[0] else 0.0 for i, j in idx], dtype=complex
            )
            var_re = float(grad.real @ self.cov @ grad.real)
            var_im = float(grad.imag @ self.cov @ grad.imag)
            out.append(
                {
                    "re": float(lam[k].real),
                    "im": float(lam[k].imag),
                    "re_95": Z95 * math.sqrt(max(var_re, 0.0)),
                    "im_95": Z95 * math.sqrt(max(var_im, 0.0)),
                }
            )
        return out

    def report(self) -> dict[str, Any]:
        """Per-row residuals, excitation, and parameter intervals as a JSON-ready dict."""
        md = self.model
        return {
            "imposed_rows": [md.state_names[i] for i in self.imposed_rows],
            "residual_rms": dict(zip(md.state_names, md.residual_rms, strict=True)),
            "normalized_residual": dict(zip(md.state_names, md.normalized_residual, strict=True)),
            "r2": dict(zip(md.state_names, md.r2, strict=True)),
            "condition_number": md.condition_number,
            "input_energy": dict(self.input_energy),
            "input_rms": dict(self.input_rms),
            "gauss_newton_iterations": self.iterations,
            "parameters_95ci": self.intervals(),
            "eigenvalues_95ci": self.eigenvalue_intervals(),
        }


def _generator(theta: np.ndarray, base: np.ndarray, free: np.ndarray) -> np.ndarray:
    """[A B c; 0] with the free entries of ``base`` set to ``theta``."""
    F = base.copy()
    F[free] = theta
    return F


def _residuals(M: np.ndarray, Z: np.ndarray, Y: np.ndarray, n: int) -> np.ndarray:
    """One-step residuals x_{k+1} - [Phi Gamma c_d] [x_k; u_k; 1]."""
    return Y - Z @ M[:n].T


def _gauss_newton(
    F0: np.ndarray, free: np.ndarray, Z: np.ndarray, Y: np.ndarray, w: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray, int]:
    """Weighted Gauss-Newton on the free generator entries; (F, J^T J, iterations)."""
    n = Y.shape[1]
    idx = np.argwhere(free)
    theta = F0[free].copy()
    JtJ = np.eye(theta.size)
    iterations = 0
    while iterations < MAX_ITER:
        iterations += 1
        F = _generator(theta, F0, free)
        M = sla.expm(F * dt)
        r = (_residuals(M, Z, Y, n) * w).ravel()
        J = np.empty((r.size, theta.size))
        for p, (i, j) in enumerate(idx):
            E = np.zeros_like(F)
            E[i, j] = dt
            dM = sla.expm_frechet(F * dt, E, compute_expm=False)
            J[:, p] = -((Z @ dM[:n].T) * w).ravel()
        JtJ = J.T @ J
        step, *_ = np.linalg.lstsq(J, -r, rcond=None)
        theta = theta + step
        if np.max(np.abs(step)) <= STEP_TOL * max(1.0, float(np.max(np.abs(theta)))):
            break
    return _generator(theta, F0, free), JtJ, iterations


def identify_structured(
    X: np.ndarray,
    U: np.ndarray,
    dt: float,
    imposed: dict[int, Any],
    *,
    episodes: Any = None,
    channels: Channels | None = None,
) -> StructuredFit:
    """Fit only the rows not in ``imposed`` ({row: (A row, B row)}, c = 0 there); see module doc.

    ``channels``: names and units of the columns (:func:`identify`'s)."""
    start = identify(X, U, dt, episodes=episodes, channels=channels)
    n, m = start.n, start.m
    F0 = np.zeros((n + m + 1, n + m + 1))
    F0[:n, :n], F0[:n, n : n + m], F0[:n, -1] = start.A, start.B, start.c
    for i, (a_row, b_row) in imposed.items():
        F0[i, :n], F0[i, n : n + m], F0[i, -1] = a_row, b_row, 0.0
    free = np.zeros_like(F0, dtype=bool)
    fitted = [i for i in range(n) if i not in imposed]
    free[fitted, :] = True
    free[n:, :] = False
    keep = same_episode(X.shape[0], episodes)
    Z = np.hstack([X[:-1], U[:-1], np.ones((X.shape[0] - 1, 1))])[keep]
    Y = X[1:][keep]
    inc = np.sqrt(np.mean((Y - Z[:, :n]) ** 2, axis=0))
    w = 1.0 / np.where(inc > 0.0, inc, 1.0)
    F, JtJ, iterations = _gauss_newton(F0, free, Z, Y, w, dt)
    A, B, c = F[:n, :n], F[:n, n : n + m], F[:n, -1]
    res = (_residuals(sla.expm(F * dt), Z, Y, n) * w).ravel()
    dof = max(res.size - int(free.sum()), 1)
    cov = float(res @ res) / dof * np.linalg.pinv(JtJ)
    std = np.zeros((n, n + m + 1))
    std[free[:n]] = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    stats = _fit_stats(X, U, A, B, c, dt, keep)
    model = _record(
        start, (A, B, c), stats, method="structured (kinematic rows imposed, ZOH Gauss-Newton)"
    )
    imposed_rows = tuple(sorted(imposed))
    return StructuredFit(
        model, imposed_rows, std, cov, free[:n], iterations, *_excitation(U, dt, start)
    )


def _excitation(
    U: np.ndarray, dt: float, start: IdentifiedModel
) -> tuple[dict[str, float], dict[str, float]]:
    """Per input: energy (sum u^2 dt) and RMS."""
    names = start.input_names
    energy = {u: float(np.sum(U[:, j] ** 2) * dt) for j, u in enumerate(names)}
    return energy, {u: float(np.sqrt(np.mean(U[:, j] ** 2))) for j, u in enumerate(names)}


def _record(
    start: IdentifiedModel,
    model: tuple[np.ndarray, np.ndarray, np.ndarray],
    stats: tuple[tuple[float, ...], ...],
    **updates: Any,
) -> IdentifiedModel:
    """The unstructured fit's record with another (A, B, c), its fit statistics and ``updates``."""
    lam = sorted_eigenvalues(model[0])
    fields = {k: getattr(start, k) for k in start.__dataclass_fields__}
    for key, value in zip(("A", "B", "c"), model, strict=True):
        frozen = np.array(value, dtype=float)
        frozen.flags.writeable = False
        fields[key] = frozen
    rms, norm, r2 = stats
    fields.update(residual_rms=rms, normalized_residual=norm, r2=r2,
                  eigenvalues=tuple(complex(z) for z in lam), **updates)  # fmt: skip
    return IdentifiedModel(**fields)


def identify_through_integrators(
    X: np.ndarray,
    U: np.ndarray,
    dt: float,
    imposed: dict[int, Any],
    scheme: IntegratorScheme,
    *,
    episodes: Any = None,
    channels: Channels | None = None,
    start: IdentifiedModel | None = None,
) -> StructuredFit:
    """The dynamic rows by least squares through JSBSim's rules, the others ``imposed``.

    ``start``: the free fit of the same data (:func:`identify`, which also checks their
    excitation), when the caller has it already; else fitted here with ``channels`` (names
    and units of the columns)."""
    if start is None:
        start = identify(X, U, dt, episodes=episodes, channels=channels)
    n, m = start.n, start.m
    if sorted(imposed) != [THETA_ROW, H_ROW] or n != 5:
        raise AftcError("identification through the integrators imposes the dtheta and dh rows")
    rows = scheme_regressors(X, U, dt, scheme, episodes)
    theta = np.zeros((n, n + m + 1))
    std = np.zeros_like(theta)
    blocks, conds = [], []
    for i in DYNAMIC_ROWS:
        Z, y = rows.regressors[i], rows.targets[i]
        col = np.sqrt(np.mean(Z**2, axis=0))
        col = np.where(col > 0.0, col, 1.0)
        conds.append(float(np.linalg.cond(Z / col)))
        sol, *_ = np.linalg.lstsq(Z / col, y, rcond=None)
        theta[i] = sol / col
        res = y - Z @ theta[i]
        dof = max(y.size - Z.shape[1], 1)
        cov = float(res @ res) / dof * np.linalg.pinv(Z.T @ Z)
        std[i] = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        blocks.append(cov)
    for i, (a_row, b_row) in imposed.items():
        theta[i, :n], theta[i, n : n + m] = a_row, b_row
    free = np.zeros_like(theta, dtype=bool)
    free[list(DYNAMIC_ROWS)] = True
    A, B, c = theta[:, :n], theta[:, n : n + m], theta[:, -1]
    pred, real, now = scheme_one_step(X, U, dt, scheme, (A, B, c), episodes)
    names = scheme.to_dict()["names"]
    model = _record(
        start,
        (A, B, c),
        residual_stats(real - pred, real - now),
        method=f"structured through JSBSim's integrators ({names['translational_rate']} "
        f"velocity, {names['rotational_rate']} rates; kinematic rows imposed)",
        n_samples=rows.frames,
        condition_number=max(conds),
    )
    cov_all = sla.block_diag(*blocks)
    return StructuredFit(
        model, tuple(sorted(imposed)), std, cov_all, free, 0, *_excitation(U, dt, start)
    )
