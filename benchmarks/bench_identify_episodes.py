"""The identification targets: episodic streams, structured identification and learned K_t on cvf.

Prints, for 120 s of data as one flight and as episodes of 10, 20 and 30 s (each from the
restored trim point with its own seed and unexcited twin): the identified short-period,
phugoid and path-mode eigenvalues against the Jacobian's (structured fit: dtheta' = dq and the
glide-path dh' imposed), their 95 % intervals, and K_t learned off-policy (VI, the pipeline's
learner settings) against the Riccati gain on the Jacobian for Q = 10 I, R = I and 0.01 I.
Targets: eigenvalues within 1 %, the path mode with the Jacobian's sign, K_t within 1 %.

    python benchmarks/bench_identify_episodes.py [--aircraft cvf] [--altitude-ft FT]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from aftc_jsb.learning import build_learning_data, learn, model_based_gain, relative_gain_error
from aftc_jsb.learning.settings import learner_options
from aftc_jsb.pipeline import collect_streams, fit_streams
from aftc_jsb.plant.linearize import jacobian
from aftc_jsb.plant.trim import trim
from aftc_jsb.sysid.episodes import altitude_band
from aftc_jsb.sysid.modes import classify_longitudinal_modes, compare_eigenvalues

TOTAL_S = 120.0
EPISODES = (None, 10.0, 20.0, 30.0)
Q = 10.0 * np.eye(5)
RS = {"R=I": 1.0, "R=0.01I": 0.01}  # times the identity


def _mode(A: np.ndarray, name: str) -> complex:
    """The Im >= 0 eigenvalue of a named longitudinal mode."""
    mode = classify_longitudinal_modes(A)[name]
    return complex(np.atleast_1d(mode["eigenvalues"])[0]) if mode else complex("nan")


def _row(point, jac, episode_s: float | None, seed: int) -> dict:
    """Fly, identify and learn once; errors against the Jacobian."""
    t0 = time.perf_counter()
    streams = collect_streams(point, jac, TOTAL_S, episode_s, seed=seed)
    t_fly = time.perf_counter() - t0
    ep = streams.episodes()
    t0 = time.perf_counter()
    _, fit = fit_streams(point, jac, streams)
    t_id = time.perf_counter() - t0
    t, X, U = streams.learner_arrays()
    m = U.shape[1]
    out = {"episodes": int(ep.max()) + 1, "fly_s": t_fly, "identify_s": t_id}
    for name in ("short_period", "phugoid"):
        ref, got = _mode(jac.a, name), _mode(fit.model.A, name)
        out[name] = abs(got - ref) / abs(ref)
    pairs = compare_eigenvalues(jac.a, fit.model.A)["pairs"]
    path = min(pairs, key=lambda p: abs(p["ref"]))
    ci = min(fit.eigenvalue_intervals(), key=lambda e: abs(complex(e["re"], e["im"])))
    out["path"] = (path["ref"].real, path["id"].real, ci["re_95"])
    out["band_ft"] = altitude_band(streams.frame)
    t0 = time.perf_counter()
    data = build_learning_data(t, X, U, learner_options(point.dt), episodes=ep)
    for label, r in RS.items():
        R = r * np.eye(m)
        result = learn(data, Q, R)
        K_ref = model_based_gain(jac.a, jac.b, Q, R)[0]
        hurwitz = bool(np.all(np.linalg.eigvals(jac.a - jac.b @ result.K).real < 0.0))
        out[label] = (relative_gain_error(result.K, K_ref), hurwitz)
    out["learn_s"] = time.perf_counter() - t0
    return out


def main() -> None:
    """Print the table for each episode length."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--aircraft", default="cvf")
    ap.add_argument("--altitude-ft", type=float, default=None)
    ap.add_argument("--seeds", default="0,100,200", help="comma-separated excitation seeds")
    args = ap.parse_args()
    seeds = [int(v) for v in args.seeds.split(",")]
    point = trim(args.aircraft, altitude_ft=args.altitude_ft)
    jac = jacobian(point)
    where = f"{args.aircraft} at {point.condition.altitude_ft:g} ft"
    print(f"{where}: {TOTAL_S:g} s of data, structured fit")
    head = "episode_s seed  N  SP err  PH err  path Jac -> id (+-95%)         K R=I  K R=0.01I"
    print(head + "  band ft      fly/id/learn s")
    for episode_s, seed in ((e, s) for e in EPISODES for s in seeds):
        try:
            r = _row(point, jac, episode_s, seed)
        except Exception as exc:
            print(f"{episode_s!s:>9} {seed:4d}  failed: {exc}")
            continue
        ref, got, half = r["path"]
        sign = "same sign" if np.sign(ref) == np.sign(got) else "WRONG sign"
        k1, k2 = r["R=I"], r["R=0.01I"]
        print(
            f"{episode_s!s:>9} {seed:4d} {r['episodes']:2d}"
            f"  {r['short_period']:6.2%}  {r['phugoid']:6.2%}"
            f"  {ref:+.5f} -> {got:+.5f} (+-{half:.5f}) {sign:10s}"
            f"  {k1[0]:5.2%}{'' if k1[1] else '!'}  {k2[0]:6.2%}{'' if k2[1] else '!'}"
            f"  [{r['band_ft'][0]:+.0f}, {r['band_ft'][1]:+.0f}]"
            f"  {r['fly_s']:.1f}/{r['identify_s']:.1f}/{r['learn_s']:.1f}"
        )


if __name__ == "__main__":
    main()
