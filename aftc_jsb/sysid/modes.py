"""Longitudinal modes of an A matrix: each root or pair, the short period and phugoid named, and
eigenvalues of two models matched (identification against the Jacobian)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from aftc_jsb.errors import AftcError
from aftc_jsb.validate import matrix


def sorted_eigenvalues(A: np.ndarray) -> np.ndarray:
    """Eigenvalues of A, largest |lambda| first, Im > 0 before its conjugate."""
    lam = np.linalg.eigvals(np.asarray(A, dtype=float))
    return lam[np.lexsort((-lam.imag, -np.abs(lam)))]


def _square(A: Any, label: str = "A") -> np.ndarray:
    A = matrix(label, A)
    if A.shape[0] != A.shape[1]:
        raise AftcError(f"{label} must be a non-empty square matrix, got shape {A.shape}")
    return A


def _mode(lam: complex, vec: np.ndarray | None = None) -> dict[str, Any]:
    wn = abs(lam)
    sigma = lam.real
    osc = lam.imag > 0.0
    out: dict[str, Any] = {
        "kind": "oscillatory" if osc else "real",
        "eigenvalues": [lam, lam.conjugate()] if osc else [complex(sigma, 0.0)],
        "wn_rad_s": float(wn),
        "zeta": float(-sigma / wn) if osc else None,
        "period_s": float(2.0 * math.pi / lam.imag) if osc else None,
        "time_constant_s": float(1.0 / abs(sigma)) if sigma != 0.0 else math.inf,
        "stable": bool(sigma < 0.0),
    }
    if vec is not None:
        out["eigenvector"] = np.abs(vec) / max(float(np.max(np.abs(vec))), 1e-300)
    return out


def _eig_groups(A: np.ndarray, rel_tol: float = 1e-9) -> list[tuple[complex, np.ndarray]]:
    """One (eigenvalue, eigenvector) per real root or per complex pair (Im > 0 member)."""
    lam, V = np.linalg.eig(A)
    scale = max(1.0, float(np.max(np.abs(lam))))
    out = []
    for j, z in enumerate(lam):
        if abs(z.imag) <= rel_tol * scale:
            out.append((complex(z.real, 0.0), V[:, j]))
        elif z.imag > 0.0:
            out.append((complex(z), V[:, j]))
    return out


def modes(A: np.ndarray) -> list[dict[str, Any]]:
    """Each real root or complex pair: eigenvalues, wn (rad/s), zeta, period or time constant.

    Sorted by natural frequency, highest first.  ``time_constant_s`` is 1/|Re lambda|
    (``stable`` tells its sign); ``period_s`` is 2 pi / Im lambda for oscillatory modes, else None.
    """
    A = _square(A)
    groups = sorted(_eig_groups(A), key=lambda g: (-abs(g[0]), -g[0].imag))
    return [_mode(z) for z, _ in groups]


def _height_like(mode: dict[str, Any], height_index: int | None) -> bool:
    vec = mode["eigenvector"]
    return height_index is not None and int(np.argmax(vec)) == height_index


def _real_pair(a: dict[str, Any], b: dict[str, Any], kind: str = "phugoid") -> dict[str, Any]:
    l1, l2 = a["eigenvalues"][0].real, b["eigenvalues"][0].real
    prod = l1 * l2
    wn = math.sqrt(abs(prod))
    return {
        "kind": f"{kind} (real)",
        "eigenvalues": [complex(l1, 0.0), complex(l2, 0.0)],
        "wn_rad_s": wn,
        "zeta": float(-(l1 + l2) / (2.0 * wn)) if wn > 0.0 else None,
        "period_s": None,
        "time_constant_s": [a["time_constant_s"], b["time_constant_s"]],
        "stable": bool(a["stable"] and b["stable"]),
        "modes": [a, b],
    }


def classify_longitudinal_modes(
    A: np.ndarray, height_index: int | str | None = "auto"
) -> dict[str, Any]:
    """Name the short-period and phugoid modes (plus height and other real modes).

    Short period: the oscillatory pair of highest wn; phugoid: the oscillatory pair of lowest wn
    (when there are two or more).  With a single oscillatory pair, the other mode is split into
    two real roots (height mode excluded): if the pair is faster than every real root it is the
    short period and the two smallest real roots form "phugoid (real)"; otherwise (an overdamped
    short period, as on F4N) it is the phugoid and the two largest form "short_period (real)".
    The height mode is a real root whose eigenvector is largest in the ``height_index`` state
    (default "auto": the last state when n == 5, the paper's dh; None disables it).
    Returns {"short_period", "phugoid", "height", "other"} (the first three may be None).
    """
    A = _square(A)
    n = A.shape[0]
    if height_index == "auto":
        height_index = 4 if n == 5 else None
    if height_index is not None and not (isinstance(height_index, int) and 0 <= height_index < n):
        raise AftcError(f"height_index = {height_index} outside 0..{n - 1}")
    all_modes = [_mode(z, v) for z, v in _eig_groups(A)]
    osc = sorted((md for md in all_modes if md["kind"] == "oscillatory"), key=_wn)
    real = sorted((md for md in all_modes if md["kind"] == "real"), key=_wn)
    height = next((md for md in real if _height_like(md, height_index)), None)
    real = [md for md in real if md is not height]
    short = osc[-1] if osc else None
    if len(osc) >= 2:
        phugoid, rest = osc[0], osc[1:-1] + real
    elif len(real) >= 2 and short is not None and _wn(short) < _wn(real[-1]):
        phugoid, short, rest = short, _real_pair(real[-1], real[-2], "short_period"), real[:-2]
    elif len(real) >= 2:
        phugoid, rest = _real_pair(real[0], real[1]), real[2:]
    else:
        phugoid, rest = None, real
    parts = [*(phugoid or {}).get("modes", []), *(short or {}).get("modes", [])]
    for md in [short, phugoid, height, *rest, *parts]:
        if md is not None:
            md.pop("eigenvector", None)
    return {"short_period": short, "phugoid": phugoid, "height": height, "other": rest}


def _wn(mode: dict[str, Any]) -> float:
    return mode["wn_rad_s"]


def compare_eigenvalues(
    A_ref: np.ndarray, A_id: np.ndarray, rel_floor: float = 1e-3
) -> dict[str, Any]:
    """Match eigenvalues of A_id to A_ref (Hungarian on |lambda_i - mu_j|); errors per pair.

    ``rel_error = |lambda - mu| / max(|lambda|, rel_floor * max|lambda_ref|)`` so that roots at
    or near zero (the height integrator) are judged against the spectrum's scale.
    """
    A_ref, A_id = _square(A_ref, "A_ref"), _square(A_id, "A_id")
    if A_ref.shape != A_id.shape:
        raise AftcError(f"A_ref is {A_ref.shape} but A_id is {A_id.shape}")
    lam = sorted_eigenvalues(A_ref)
    mu = np.linalg.eigvals(A_id)
    rows, cols = linear_sum_assignment(np.abs(lam[:, None] - mu[None, :]))
    floor = rel_floor * float(np.max(np.abs(lam)))
    pairs = []
    abs_errors, rel_errors = [], []
    for i, j in zip(rows, cols, strict=True):
        err = float(abs(lam[i] - mu[j]))
        denom = max(float(abs(lam[i])), floor)
        rel = err / denom if denom > 0.0 else (0.0 if err == 0.0 else math.inf)
        pairs.append(
            {"ref": complex(lam[i]), "id": complex(mu[j]), "abs_error": err, "rel_error": rel}
        )
        abs_errors.append(err)
        rel_errors.append(rel)
    return {"pairs": pairs, "max_abs_error": max(abs_errors), "max_rel_error": max(rel_errors)}
