"""Off-policy learning of K_t from streams logged on the JSBSim 6-DOF of ``cvf``.

Run: python benchmarks/bench_learning_6dof.py [--quick] [--seeds N] [--jobs J] [--altitude FT]

Flies the 6-DOF (plus its unexcited twin, see ``aftc_jsb.sysid.streams``) under an exploration
multisine and a behaviour LQR, learns K for Q = 10 I, R = I and R = 0.01 I with VI and PI, and
compares it with the model-based K (Riccati on the Jacobian at the trim point).  Prints:

1. the headline for the pipeline defaults and for the recommended setting: relative gain errors,
   Hurwitz check of A - B K_learned on the Jacobian, learning wall time for the 120 s record;
2. one-at-a-time sweeps around the recommended setting: data length, amplitude, band, phases,
   behaviour gain, altitude; interval length, quadrature/window; measurement noise;
3. the best setting found.

Columns: ``Jac`` = |K_learned - K_jac| / |K_jac| (the target, <= 5 %); ``id-Jac`` = the same for
the Riccati gain of the structured model identified through JSBSim's integrators
(``aftc_jsb.sysid.structured.identify_through_integrators``) on the same,
noise-free flight: how far the 6-DOF data themselves are from the Jacobian; ``L-id`` = learned
vs identified gain: how far the learner is from what the data say.  Errors are mean (max) over
the seeds of the multisine phases (Schroeder phases ignore the seed: one flight).  ``mid %`` in
the headline compares with the Jacobian trimmed at the record's mean altitude.  PI starts from
the behaviour gain, else from the Jacobian LQR of Q = 100 I.

Measured (JSBSim 1.3.3, --quick, 2500 ft, one 120 s flight; the learner sees the streams
through JSBSim's integrators, the identified model is the structured fit through them):
recommended setting 1.37 % (R = I) and 0.99 % (R = 0.01 I), 60 s of data 0.91 % and 0.90 %,
the pipeline's exploration 2.12 % and 1.62 %, Hurwitz everywhere; the identified model's gain
is itself 1.7 % and 1.35 % from K_jac. One long flight descends 1,800 ft: the pipeline flies
20 s episodes instead, where the same learner is within 0.25-0.35 %
(``benchmarks/bench_identify_episodes.py``).
A full run takes about 2 minutes on 2 cores (flights in 2 processes).
"""

from __future__ import annotations

import argparse
import contextlib
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import scipy.linalg as sla

from aftc_jsb.errors import AftcError
from aftc_jsb.learning import build_learning_data, learn, model_based_gain, relative_gain_error
from aftc_jsb.learning.settings import DataOptions
from aftc_jsb.pipeline import (
    BEHAVIOUR_Q,
    BEHAVIOUR_R,
    EXCITATION_AMPLITUDE,
    EXCITATION_BAND_HZ,
)
from aftc_jsb.plant.coords import paper_coordinates
from aftc_jsb.plant.linearize import LinearModel, jacobian
from aftc_jsb.plant.trim import trim
from aftc_jsb.sysid.excitation import ExcitationSpec, MultisineSpec, generate
from aftc_jsb.sysid.streams import collect
from aftc_jsb.sysid.structured import identify_through_integrators, kinematic_rows

AIRCRAFT = "cvf"
SPEED_KT, GAMMA_DEG = 140.0, -3.5
N_STATES = 5
Q_LEARN = 10.0 * np.eye(N_STATES)
R_VALUES = (1.0, 0.01)
TARGET = 0.05
FT = 0.3048


@dataclass(frozen=True)
class Flight:
    """What is flown: record, exploration multisine, behaviour LQR (Q = bq I, R = br I)."""

    duration_s: float = 120.0
    scale: float = 1.0  # times EXCITATION_AMPLITUDE (peaks de 1 deg, dc 2 deg, dp 8 %)
    band_hz: tuple[float, float] = (0.02, 2.0)
    phases: str = "random"
    bq: float = 1.0
    br: float = 10.0
    altitude_ft: float = 2500.0
    seed: int = 0

    def key(self) -> Flight:
        """Schroeder phases do not depend on the seed: one flight for all seeds."""
        return replace(self, seed=0) if self.phases == "schroeder" else self


@dataclass(frozen=True)
class Learner:
    """How the streams are turned into learning data, and the measurement noise added."""

    window: str = "smooth"
    quadrature: str = "trapezoid"
    interval_frames: int | None = 48
    stride_frames: int | None = None
    noise: float = 0.0  # fraction of each channel's rms, white, seeded

    def options(self) -> DataOptions:
        """The options of build_learning_data."""
        return DataOptions(
            window=self.window,
            quadrature=self.quadrature,
            interval_frames=self.interval_frames,
            stride_frames=self.stride_frames,
        )

    def label(self) -> str:
        """Short description."""
        L = "auto" if self.interval_frames is None else f"{self.interval_frames}"
        return f"{self.window}/{self.quadrature} L={L}"


DEFAULT_FLIGHT = Flight(
    band_hz=tuple(EXCITATION_BAND_HZ), phases="schroeder", bq=BEHAVIOUR_Q, br=BEHAVIOUR_R
)
DEFAULT_LEARNER = Learner(window="box", quadrature="corrected", interval_frames=None)
BASE_FLIGHT = Flight()
BASE_LEARNER = Learner()


# --------------------------------------------------------------------------- flights


_POINTS: dict[float, tuple[Any, LinearModel]] = {}


def trim_point(altitude_ft: float) -> tuple[Any, LinearModel]:
    """Trim point and Jacobian at the glide-slope condition (cached per process)."""
    if altitude_ft not in _POINTS:
        point = trim(AIRCRAFT, SPEED_KT, GAMMA_DEG, altitude_ft)
        _POINTS[altitude_ft] = (point, jacobian(point))
    return _POINTS[altitude_ft]


def lqr(A: np.ndarray, B: np.ndarray, q: float, r: float) -> np.ndarray:
    """LQR gain for Q = q I, R = r I."""
    n, m = B.shape
    P = sla.solve_continuous_are(A, B, q * np.eye(n), r * np.eye(m))
    return B.T @ P / r


def fly(f: Flight) -> dict[str, Any]:
    """Fly one excited record plus its twin; the twin-referenced arrays and what went on."""
    point, jac = trim_point(f.altitude_ft)
    names = tuple(jac.input_names)
    amp = tuple(f.scale * EXCITATION_AMPLITUDE[n] for n in names)
    signal = MultisineSpec(amplitude=amp, band_hz=f.band_hz, seed=f.seed, phases=f.phases)
    spec = ExcitationSpec(signal, duration_s=f.duration_s, dt=point.dt, input_names=names)
    Kb = lqr(jac.a, jac.b, f.bq, f.br)
    t0 = time.perf_counter()
    streams = collect(point, generate(spec), Kb, reference=True)
    wall = time.perf_counter() - t0
    _, X_raw, U_raw = streams.arrays()
    t, X, U = streams.learner_arrays()  # what the pipeline's learner sees
    h = streams.frame["raw_position/h-sl-ft"].to_numpy()
    return {
        "flight": f,
        "t": t,
        "X": X,
        "U": U,
        "X_raw": X_raw,
        "U_raw": U_raw,
        "scheme": streams.integrators(),
        "point": point,
        "Kb": Kb,
        "termination": streams.termination,
        "h_ft": (float(h[0]), float(h.mean()), float(h.min())),
        "wall_s": wall,
    }


def fly_all(flights: list[Flight], jobs: int) -> dict[Flight, dict[str, Any]]:
    """Fly each distinct flight once (in ``jobs`` processes)."""
    keys = list(dict.fromkeys(f.key() for f in flights))
    if jobs > 1 and len(keys) > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            results = list(pool.map(fly, keys))
    else:
        results = [fly(k) for k in keys]
    return dict(zip(keys, results, strict=True))


# --------------------------------------------------------------------------- evaluation


def references(rec: dict[str, Any]) -> dict[str, Any]:
    """Jacobian and identified-model Riccati gains for each R (cached on the record)."""
    if "ref" in rec:
        return rec["ref"]
    _, jac = trim_point(rec["flight"].altitude_ft)
    out: dict[str, Any] = {"jac": jac, "K_jac": {}, "K_id": {}}
    try:
        point = rec["point"]
        rows = kinematic_rows(paper_coordinates(point).vt0_mps, point.gamma_deg, m=jac.b.shape[1])
        X, U = rec["X_raw"], rec["U_raw"]
        fit = identify_through_integrators(X, U, point.dt, rows, rec["scheme"])
        A_id, B_id = fit.model.A, fit.model.B
    except AftcError:
        A_id = B_id = None
    for r in R_VALUES:
        R = r * np.eye(jac.b.shape[1])
        out["K_jac"][r] = model_based_gain(jac.a, jac.b, Q_LEARN, R)[0]
        out["K_id"][r] = None
        if A_id is not None:
            with contextlib.suppress(AftcError):
                out["K_id"][r] = model_based_gain(A_id, B_id, Q_LEARN, R)[0]
    rec["ref"] = out
    return out


def noisy(rec: dict[str, Any], level: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """X, U plus white noise of ``level`` times each channel's rms (seeded)."""
    X, U = rec["X"], rec["U"]
    if level == 0.0:
        return X, U
    rng = np.random.default_rng(1000 + seed)
    Z = np.hstack([X, U])
    Z = Z + level * np.sqrt(np.mean(Z**2, axis=0)) * rng.standard_normal(Z.shape)
    return Z[:, : X.shape[1]], Z[:, X.shape[1] :]


def hurwitz(jac: LinearModel, K: np.ndarray) -> float:
    """Max real part of eig(A - B K) on the Jacobian."""
    return float(np.linalg.eigvals(jac.a - jac.b @ K).real.max())


def evaluate(
    rec: dict[str, Any], lrn: Learner, methods: tuple[str, ...] = ("vi",)
) -> dict[str, Any]:
    """Learn K for each R (and method); errors vs Jacobian and identified gains, timing."""
    ref = references(rec)
    jac = ref["jac"]
    X, U = noisy(rec, lrn.noise, rec["flight"].seed)
    out: dict[str, Any] = {}
    t0 = time.perf_counter()
    try:
        data = build_learning_data(rec["t"], X, U, lrn.options())
    except AftcError as exc:
        return {"error": str(exc)}
    out["build_s"] = time.perf_counter() - t0
    for method in methods:
        for r in R_VALUES:
            R = r * np.eye(jac.b.shape[1])
            key = (method, r)
            t1 = time.perf_counter()
            res, k0, errors = None, "", []
            for k0, K0 in pi_starts(rec, R) if method == "pi" else [("", None)]:
                try:
                    res = learn(data, Q_LEARN, R, method=method, K0=K0)
                    break
                except AftcError as exc:
                    errors.append(f"{k0 or method}: {str(exc).split(' (')[0]}")
            if res is None:
                out[key] = {"error": "; ".join(errors)}
                continue
            K = res.K
            K_id = ref["K_id"][r]
            out[key] = {
                "K": K,
                "jac": relative_gain_error(K, ref["K_jac"][r]),
                "id_jac": (
                    relative_gain_error(K_id, ref["K_jac"][r]) if K_id is not None else np.nan
                ),
                "l_id": relative_gain_error(K, K_id) if K_id is not None else np.nan,
                "hurwitz": hurwitz(jac, K),
                "learn_s": time.perf_counter() - t1,
                "iterations": res.iterations,
                "k0": k0,
            }
    return out


def pi_starts(rec: dict[str, Any], R: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """Stabilising K0 candidates for PI, tried in turn: the behaviour gain the data were flown
    with, then the Jacobian LQR of a 10x stronger Q (closer to the answer)."""
    jac = references(rec)["jac"]
    K_strong = model_based_gain(jac.a, jac.b, 10.0 * Q_LEARN, R)[0]
    return [("K0 = behaviour gain", rec["Kb"]), ("K0 = LQR(Jacobian, 100 I, R)", K_strong)]


# --------------------------------------------------------------------------- printing


def pct(v: float) -> str:
    """A fraction as a percentage, or '-' when missing."""
    return "    -" if v is None or not np.isfinite(v) else f"{100.0 * v:5.2f}"


def summarise(results: list[dict[str, Any]], method: str = "vi") -> dict[str, Any]:
    """Mean/max over seeds of each column, failure count, Hurwitz of every learned K."""
    s: dict[str, Any] = {"fail": 0, "n": len(results), "stable": True}
    for r in R_VALUES:
        vals: dict[str, list[float]] = {"jac": [], "id_jac": [], "l_id": []}
        for res in results:
            cell = res.get((method, r))
            if cell is None or "error" in cell:
                s["fail"] += 1
                s.setdefault("why", (cell or res).get("error", "?"))
                continue
            for k in vals:
                vals[k].append(cell[k])
            s["stable"] &= cell["hurwitz"] < 0.0
        for k, v in vals.items():
            s[(k, r)] = (float(np.mean(v)), float(np.max(v))) if v else (np.nan, np.nan)
    return s


HEADER = (
    f"{'':38s} {'R = I':^29s}   {'R = 0.01 I':^29s}\n"
    f"{'setting':38s} {'Jac mean(max)':>14s} {'id-Jac':>6s} {'L-id':>6s}   "
    f"{'Jac mean(max)':>14s} {'id-Jac':>6s} {'L-id':>6s}  Hurwitz"
)


def row(label: str, s: dict[str, Any]) -> str:
    """One table row from a summary."""
    cells = []
    for r in R_VALUES:
        m, mx = s[("jac", r)]
        cells.append(
            f"{pct(m)} ({pct(mx)}) {pct(s[('id_jac', r)][0]):>6s} {pct(s[('l_id', r)][0]):>6s}"
        )
    tail = "yes" if s["stable"] else "NO"
    if s["fail"]:
        tail += f"  {s['fail']} failed: {s.get('why', '')[:60]}"
    return f"{label:38s} {cells[0]:>29s}   {cells[1]:>29s}  {tail}"


def headline(name: str, rec: dict[str, Any], lrn: Learner) -> None:
    """Section 1 for one (flight, learner) pair, seed 0."""
    f = rec["flight"]
    runs = [evaluate(rec, lrn, methods=("vi", "pi")) for _ in range(3)]  # best-of-3 timing
    res = runs[0]
    for key, cell in res.items():
        if key == "build_s":
            res[key] = min(r[key] for r in runs)
        elif isinstance(cell, dict) and "learn_s" in cell:
            cell["learn_s"] = min(r[key]["learn_s"] for r in runs)
    ref = rec["ref"]
    h0, hmean, hmin = rec["h_ft"]
    print(
        f"\n-- {name}: {f.duration_s:g} s from {f.altitude_ft:g} ft, band {f.band_hz[0]:g}-"
        f"{f.band_hz[1]:g} Hz, amplitude x{f.scale:g}, {f.phases} phases, behaviour LQR "
        f"Q={f.bq:g} I R={f.br:g} I; learner {lrn.label()}"
    )
    print(
        f"   flight: {rec['termination']}, altitude {h0:.0f} -> {hmin:.0f} ft, 6-DOF + twin "
        f"{rec['wall_s']:.2f} s wall; build_learning_data {1e3 * res.get('build_s', np.nan):.0f} ms"
        " (learn ms below: best of 3)"
    )
    _, jac_mid = trim_point(round(hmean))
    print(
        f"   {'R':6s} {'':3s} {'Jac %':>6s} {'mid %':>6s} {'id-Jac':>6s} {'L-id':>6s} "
        f"{'maxRe(A-BK)':>11s} {'learn ms':>8s} {'iter':>5s}"
    )
    drift = []
    for r in R_VALUES:
        K_jac = ref["K_jac"][r]
        R = r * np.eye(K_jac.shape[0])
        K_mid = model_based_gain(jac_mid.a, jac_mid.b, Q_LEARN, R)[0]
        drift.append(f"{pct(relative_gain_error(K_mid, K_jac)).strip()} % (R={r:g})")
        for method in ("vi", "pi"):
            c = res.get((method, r), {"error": res.get("error", "?")})
            if "error" in c:
                print(f"   {r:<6g} {method.upper():3s} failed: {c['error'][:150]}")
                continue
            stable = "ok" if c["hurwitz"] < 0 else "NO"
            print(
                f"   {r:<6g} {method.upper():3s} {pct(c['jac']):>6s} "
                f"{pct(relative_gain_error(c['K'], K_mid)):>6s} {pct(c['id_jac']):>6s} "
                f"{pct(c['l_id']):>6s} {c['hurwitz']:+8.3f} {stable} "
                f"{1e3 * c['learn_s']:8.0f} {c['iterations']:5d}"
                + (f"  {c['k0']}" if c["k0"] else "")
            )
    print(
        f"   (mid % = vs the Jacobian trimmed at the record's mean altitude {hmean:.0f} ft; "
        f"that gain differs from K_jac by {', '.join(drift)})"
    )
    c = res.get(("vi", 1.0), {})
    if "K" in c:
        np.set_printoptions(precision=3, suppress=True, linewidth=120)
        print("   K_learned (VI, R = I):\n" + _indent(c["K"]))
        print("   K_jac (R = I):\n" + _indent(ref["K_jac"][1.0]))


def _indent(a: np.ndarray) -> str:
    return "\n".join("     " + line for line in str(a).splitlines())


# --------------------------------------------------------------------------- sweeps


def flight_sweeps(quick: bool, altitude: float) -> list[tuple[str, str, Flight]]:
    """(group, label, flight) rows varied one at a time from BASE_FLIGHT."""
    b = replace(BASE_FLIGHT, altitude_ft=altitude)
    rows: list[tuple[str, str, Flight]] = [("base", "recommended flight", b)]
    durations = (30.0, 60.0, 90.0) if not quick else (60.0,)
    rows += [("length", f"{d:g} s", replace(b, duration_s=d)) for d in durations]
    scales = (0.5, 2.0) if not quick else (2.0,)
    rows += [("amplitude", f"x{s:g}", replace(b, scale=s)) for s in scales]
    bands = ((0.01, 1.0), (0.005, 0.5), (0.05, 2.0)) if not quick else ((0.01, 1.0),)
    rows += [("band", f"{lo:g}-{hi:g} Hz", replace(b, band_hz=(lo, hi))) for lo, hi in bands]
    rows += [("phases", "schroeder", replace(b, phases="schroeder"))]
    gains = ((BEHAVIOUR_Q, BEHAVIOUR_R), (0.1, 10.0), (1.0, 1.0)) if not quick else ((0.01, 10.0),)
    rows += [("behaviour", f"Q={q:g} I, R={r:g} I", replace(b, bq=q, br=r)) for q, r in gains]
    if not quick:
        rows += [("altitude", "6000 ft, 120 s", replace(b, altitude_ft=6000.0))]
        rows += [("altitude", "6000 ft, 240 s", replace(b, altitude_ft=6000.0, duration_s=240.0))]
    rows += [("defaults", "pipeline defaults (flight only)", DEFAULT_FLIGHT)]
    return rows


def learner_sweeps(quick: bool) -> list[tuple[str, str, Learner]]:
    """(group, label, learner) rows on the base flight."""
    b = BASE_LEARNER
    combos = [
        ("box", "corrected"),
        ("box", "trapezoid"),
        ("smooth", "trapezoid"),
        ("smooth", "corrected"),
    ]
    lengths: tuple[int | None, ...] = (12, 24, 48, 96, None) if not quick else (24, None)
    rows = []
    for w, q in combos if not quick else combos[::2]:
        for L in lengths:
            lrn = replace(b, window=w, quadrature=q, interval_frames=L)
            rows.append(("interval", lrn.label(), lrn))
    noise_learners = [
        replace(b, window="box", quadrature="corrected", interval_frames=24),
        replace(b, window="box", quadrature="corrected", interval_frames=None),
        replace(b, window="smooth", quadrature="trapezoid", interval_frames=48),
        replace(b, window="smooth", quadrature="trapezoid", interval_frames=96),
        replace(b, window="smooth", quadrature="corrected", interval_frames=48),
        replace(b, window="smooth", quadrature="corrected", interval_frames=96),
    ]
    for lvl in (0.005, 0.01):
        for lrn in noise_learners if not quick else noise_learners[::2]:
            lrn = replace(lrn, noise=lvl)
            rows.append(("noise", f"{100 * lvl:g} % rms, {lrn.label()}", lrn))
    return rows


def best_settings(table: list[tuple[str, str, dict[str, Any]]]) -> None:
    """Section 3: the best clean and the best noisy row, and the recommendation."""
    print("\n== 3. best setting ==")
    clean = [x for x in table if x[0] != "noise" and x[2]["fail"] == 0 and x[2]["stable"]]
    for crit, key in (
        ("R = I (mean)", lambda x: x[2][("jac", 1.0)][0]),
        ("max over R of the worst seed", lambda x: max(x[2][("jac", r)][1] for r in R_VALUES)),
    ):
        g, label, s = min(clean, key=key)
        print(row(f"  best by {crit}: [{g}] {label}", s))
    noisy_rows = [x for x in table if x[0] == "noise" and x[2]["fail"] == 0 and x[2]["stable"]]
    if noisy_rows:
        g, label, s = min(noisy_rows, key=lambda x: max(x[2][("jac", r)][0] for r in R_VALUES))
        print(row(f"  best with noise: {label}", s))
    print(
        f"  recommended: {BASE_FLIGHT.duration_s:g} s, band {BASE_FLIGHT.band_hz[0]:g}-"
        f"{BASE_FLIGHT.band_hz[1]:g} Hz, amplitude x{BASE_FLIGHT.scale:g} of "
        f"{EXCITATION_AMPLITUDE}, {BASE_FLIGHT.phases} phases, behaviour LQR Q={BASE_FLIGHT.bq:g}"
        f" I R={BASE_FLIGHT.br:g} I; learner {BASE_LEARNER.label()}"
    )


def main(argv: list[str] | None = None) -> int:
    """Fly, learn and print the report."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer rows, one seed")
    ap.add_argument("--seeds", type=int, default=4, help="multisine phase seeds (default 4)")
    ap.add_argument("--jobs", type=int, default=2, help="processes for the flights (default 2)")
    ap.add_argument("--altitude", type=float, default=2500.0, help="trim altitude, ft")
    args = ap.parse_args(argv)
    seeds = range(1 if args.quick else max(1, args.seeds))
    t_start = time.perf_counter()
    fsweeps = flight_sweeps(args.quick, args.altitude)
    lsweeps = learner_sweeps(args.quick)
    flights = [replace(f, seed=s) for _, _, f in fsweeps for s in seeds]
    default_alt = replace(DEFAULT_FLIGHT, altitude_ft=args.altitude)
    flights.append(default_alt)
    recs = fly_all(flights, args.jobs)
    t_fly = time.perf_counter() - t_start
    n_frames = sum(len(r["t"]) for r in recs.values())
    print(
        f"== off-policy learning on the JSBSim 6-DOF ({AIRCRAFT}, {SPEED_KT:g} kt CAS, "
        f"{GAMMA_DEG:g} deg); Q = 10 I; target |K - K_jac| / |K_jac| <= {100 * TARGET:g} % =="
    )
    print(
        f"{len(recs)} flights ({n_frames / 120:.0f} s of 6-DOF data, each with its twin) in "
        f"{t_fly:.1f} s wall, {args.jobs} process(es); seeds {list(seeds)}"
    )

    print("\n== 1. headline (seed 0) ==")
    headline(
        "pipeline defaults (Schroeder 0.01-1 Hz, behaviour Q=0.01 I R=10 I, box/corrected auto)",
        recs[default_alt.key()],
        DEFAULT_LEARNER,
    )
    base = replace(BASE_FLIGHT, altitude_ft=args.altitude)
    headline("recommended", recs[base.key()], BASE_LEARNER)

    print("\n== 2a. flight settings (learner: " + BASE_LEARNER.label() + ") ==")
    print(HEADER)
    table: list[tuple[str, str, dict[str, Any]]] = []
    group = None
    for g, label, f in fsweeps:
        if g != group:
            print(f"[{g}]")
            group = g
        res = [evaluate(recs[replace(f, seed=s).key()], BASE_LEARNER) for s in seeds]
        s = summarise(res)
        table.append((g, label, s))
        print(row("  " + label, s))

    print("\n== 2b. learner settings on the recommended flight (interval, window, noise) ==")
    print(HEADER)
    group = None
    for g, label, lrn in lsweeps:
        if g != group:
            print(f"[{g}]")
            group = g
        res = [evaluate(recs[replace(base, seed=s).key()], lrn) for s in seeds]
        s = summarise(res)
        table.append((g, label, s))
        print(row("  " + label, s))
    res = [evaluate(recs[default_alt.key()], DEFAULT_LEARNER)]
    s = summarise(res)
    print("[defaults]")
    print(row("  pipeline defaults (flight + learner)", s))

    best_settings(table)
    print(f"\ntotal wall time {time.perf_counter() - t_start:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
