"""Benchmark of aftc_jsb.learning: gain error against scipy's CARE, sensitivity, wall time.

Run: python benchmarks/bench_learning.py [--model data/<aircraft>/linear_model_jacobian.json]
A model file is JSON with keys "A" (n x n) and "B" (n x m), lists of lists.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable

import numpy as np
from scipy.linalg import solve_continuous_are

from aftc_jsb.errors import AftcError
from aftc_jsb.learning import build_learning_data, learn, relative_gain_error
from aftc_jsb.learning.settings import DataOptions
from aftc_jsb.learning.synthetic import (
    approach_aircraft,
    exact_learning_data,
    multisine,
    random_unstable,
    zoh_simulate,
)

DT = 1.0 / 120.0
SMOOTH = DataOptions(window="smooth", quadrature="trapezoid", interval_frames=120, stride_frames=30)


def care_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Reference K = R^-1 B^T P from scipy's CARE."""
    return np.linalg.solve(R, B.T @ solve_continuous_are(A, B, Q, R))


def plant_case(
    A: np.ndarray, B: np.ndarray, seconds: float = 60.0, amp: float = 1.0, seed: int = 0
) -> dict:
    n, m = B.shape
    Kb = 0.5 * care_gain(A, B, np.eye(n), np.eye(m))  # LQR gain margin: 0.5 K stabilises
    streams = zoh_simulate(A, B, DT, multisine(int(seconds / DT) + 1, m, DT, seed, amp=amp), Kb)
    t, X, U = streams
    return {"A": A, "B": B, "Kb": Kb, "t": t, "X": X, "U": U, "streams": streams}


def err(fn: Callable[[], np.ndarray], ref: np.ndarray) -> str:
    try:
        return f"{relative_gain_error(fn(), ref):9.2e}"
    except AftcError as exc:
        return f"  refused ({str(exc)[:40]}...)"


def accuracy(name: str, A: np.ndarray, B: np.ndarray) -> None:
    n, m = B.shape
    c = plant_case(A, B)
    Q = 10.0 * np.eye(n)
    print(
        f"\n== {name}: n={n}, m={m}, open-loop eig max Re "
        f"{np.linalg.eigvals(A).real.max():+.4f}; 60 s at 120 Hz, multisine + 0.5 K_lqr =="
    )
    print(f"{'R':>6} {'data':<28} {'VI':>9} {'PI(K0=Kb)':>10} {'VI iters':>9}")
    for r in (1.0, 0.01):
        R = r * np.eye(m)
        ref = care_gain(A, B, Q, R)
        variants = [
            ("(a) exact integrals", exact_learning_data(A, B, DT, c["streams"])),
            (
                "(b) 120 Hz, trapezoid",
                build_learning_data(c["t"], c["X"], c["U"], DataOptions(quadrature="trapezoid")),
            ),
            ("(b) 120 Hz, corrected (dflt)", build_learning_data(c["t"], c["X"], c["U"])),
            (
                "(b) 120 Hz, smooth window",
                build_learning_data(
                    c["t"],
                    c["X"],
                    c["U"],
                    DataOptions(window="smooth", interval_frames=120, stride_frames=30),
                ),
            ),
        ]
        for label, data in variants:
            vi = learn(data, Q, R)
            print(
                f"{r:6g} {label:<28} {relative_gain_error(vi.K, ref):9.2e} "
                f"{err(lambda d=data, R=R: learn(d, Q, R, 'pi', c['Kb']).K, ref):>10} "
                f"{vi.iterations:9d}"
            )
    data = build_learning_data(c["t"], c["X"], c["U"])
    print(
        "PI from K0 = 0:",
        err(
            lambda: learn(data, Q, np.eye(m), "pi", np.zeros((m, n))).K,
            care_gain(A, B, Q, np.eye(m)),
        ),
    )


def sensitivity(A: np.ndarray, B: np.ndarray) -> None:
    n, m = B.shape
    Q, R = 10.0 * np.eye(n), np.eye(m)
    ref = care_gain(A, B, Q, R)

    def vi_err(
        c: dict,
        noise: float = 0.0,
        absolute: bool = False,
        seed: int = 5,
        options: DataOptions | None = None,
    ) -> str:
        X, U = c["X"], c["U"]
        if noise:
            rng = np.random.default_rng(seed)
            sx = noise if absolute else noise * X.std(axis=0)
            su = noise if absolute else noise * U.std(axis=0)
            X = X + sx * rng.normal(size=X.shape)
            U = U + su * rng.normal(size=U.shape)
        try:
            K = learn(build_learning_data(c["t"], X, U, options), Q, R).K
            return f"{relative_gain_error(K, ref):9.2e}"
        except AftcError as exc:
            return f"refused: {str(exc)[:50]}"

    print("\n-- VI error vs data length (noise-free | 1 % noise, box | 1 % noise, smooth) --")
    for sec in (10, 20, 60, 120):
        c = plant_case(A, B, seconds=sec)
        print(f"{sec:5d} s  {vi_err(c)} | {vi_err(c, 0.01)} | {vi_err(c, 0.01, options=SMOOTH)}")
    print("\n-- VI error vs excitation amplitude (absolute noise 0.005 per channel) --")
    for amp in (0.1, 0.3, 1.0, 3.0):
        c = plant_case(A, B, amp=amp)
        print(f"amp {amp:4.1f}  noise-free {vi_err(c)}  noisy {vi_err(c, 0.005, absolute=True)}")
    print("\n-- VI error vs interval length (60 s; noise-free | 1 % noise) --")
    c = plant_case(A, B)
    for L in (6, 12, 30, 60, 90):
        opt = DataOptions(interval_frames=L)
        print(
            f"{L:3d} frames ({L * DT:5.3f} s)  {vi_err(c, options=opt)} | "
            f"{vi_err(c, 0.01, options=opt)}"
        )
    print("\n-- VI error vs measurement noise (fraction of channel rms; box | smooth window) --")
    for noise in (1e-4, 1e-3, 3e-3, 1e-2, 3e-2):
        print(f"{noise:7.0e}  {vi_err(c, noise)} | {vi_err(c, noise, options=SMOOTH)}")


def wall_time(A: np.ndarray, B: np.ndarray, label: str) -> None:
    n, m = B.shape
    c = plant_case(A, B)
    Q = 10.0 * np.eye(n)
    for r in (1.0, 0.01):
        R = r * np.eye(m)
        rows = []
        for method in ("vi", "pi"):
            best_b, best_l = np.inf, np.inf
            for _ in range(7):
                t0 = time.perf_counter()
                data = build_learning_data(c["t"], c["X"], c["U"])
                t1 = time.perf_counter()
                res = learn(data, Q, R, method, c["Kb"] if method == "pi" else None)
                t2 = time.perf_counter()
                best_b, best_l = min(best_b, t1 - t0), min(best_l, t2 - t1)
            rows.append(
                f"{method.upper()} build {best_b * 1e3:5.1f} ms + learn "
                f"{best_l * 1e3:5.1f} ms ({res.iterations} it)"
            )
        print(f"{label} R={r:g}: " + " | ".join(rows))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", help="JSON file with keys A, B (lists of lists)")
    ap.add_argument("--quick", action="store_true", help="skip the sensitivity tables")
    args = ap.parse_args(argv)
    cases = [
        ("random unstable 5x3 (seed 3)", *random_unstable()),
        ("approach aircraft-like 5x3", *approach_aircraft()),
    ]
    if args.model:
        with open(args.model, encoding="utf-8") as fh:
            model = json.load(fh)
        cases.append((args.model, np.array(model["A"], float), np.array(model["B"], float)))
    for name, A, B in cases:
        accuracy(name, A, B)
    if not args.quick:
        for name, A, B in cases:
            print(f"\n== sensitivity, {name} ==")
            sensitivity(A, B)
    print("\n== wall time, best of 7, 60 s of 120 Hz streams (7201 frames) ==")
    for name, A, B in cases:
        wall_time(A, B, name)
    return 0


if __name__ == "__main__":
    sys.exit(main())
