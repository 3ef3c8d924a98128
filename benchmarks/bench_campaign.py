"""Benchmark of campaigns: throughput (runs/s) on 1 and 2 process-pool workers and the
speed-up, measured side by side (alternating, best of --repeat) on one campaign.

Run: python benchmarks/bench_campaign.py [--runs 32] [--duration 20] [--plant 6dof]
                                         [--repeat 3] [--start-method fork|spawn|forkserver]

Reported per worker count: end to end (pool start, warm-up, runs, table; no figure), the
execution phase alone (workers already warm), and the mean time of one run inside a worker.
A serial in-process loop over the same runs gives the per-run cost without any pool.

Workers run with one BLAS thread (aftc_jsb.experiments.campaign.limit_blas_threads, through
threadpoolctl): with OpenBLAS's default of one thread per core, an idle BLAS thread spins after
every call, so each run kept a second core busy (user time twice the wall time) and two workers
gained nothing (speed-up 0.8-1.0 on this 2-core machine before the limit, 1.7-2.0 after).

The machine's own parallel capacity is measured alongside: a pure-Python loop in 1 and in 2
processes at once (no JSBSim, no pool, nothing shared). On a virtual machine whose host is
busy, two vCPUs may not give twice the compute; the campaign cannot beat that ratio.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from aftc_jsb.experiments.campaign import (
    CampaignSettings,
    CampaignSpec,
    execute_run,
    expand,
    limit_blas_threads,
    parse_spec,
    run_campaign,
    warm_up,
)


def bench_spec(runs: int, duration: float, plant: str) -> CampaignSpec:
    """``runs`` fault-loss runs over rho in [0.05, 0.95] (the runs' costs are alike)."""
    rhos = [round(float(r), 4) for r in np.linspace(0.05, 0.95, runs)]
    return parse_spec(
        {
            "name": "bench",
            "base": "fault-loss",
            "plant": plant,
            "duration_s": duration,
            "grid": {"faults[0].rho": rhos},
        }
    )


def one(spec: CampaignSpec, workers: int, start_method: str | None) -> dict[str, Any]:
    """One campaign on ``workers`` workers: wall times and per-run times."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        df = run_campaign(
            spec,
            tmp,
            CampaignSettings(
                workers=workers, progress=False, plot=False, start_method=start_method
            ),
        )
        total = time.perf_counter() - t0
        info = json.loads((Path(tmp) / "campaign.json").read_text())
    if not (df["status"] == "ok").all():
        raise SystemExit(f"benchmark runs failed: {df.loc[df.status != 'ok', 'error'].tolist()}")
    t = info["timing_s"]
    return {
        "total_s": total,
        "pool_start_s": t["pool_start_s"],
        "execute_s": t["execute_s"] - t["pool_start_s"],
        "run_s": float(df["wall_s"].mean()),
        "backend": info["backend"],
    }


def _burn(n: int = 5_000_000) -> float:
    t0 = time.perf_counter()
    s = 0
    for i in range(n):
        s += i
    return time.perf_counter() - t0


def cpu_capacity() -> float:
    """Throughput of 2 processes running a pure-Python loop at once over 1 alone (ideal 2)."""
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(2) as pool:
        pool.map(_burn, [10_000, 10_000])
        alone = min(pool.apply(_burn) for _ in range(2))
        t0 = time.perf_counter()
        pool.map(_burn, [5_000_000, 5_000_000], chunksize=1)
        both = time.perf_counter() - t0
    return 2 * alone / both


def serial(spec: CampaignSpec) -> float:
    """Mean seconds per run, in this process, after a warm-up (no pool at all), with one BLAS
    thread like the workers."""
    runs = expand(spec)
    warm_up(runs[0].scenario, spec.plant)
    limit_blas_threads(1)
    t0 = time.perf_counter()
    for r in runs:
        res = execute_run({"run_id": r.run_id, "scenario": r.scenario, "plant": spec.plant})
        assert res["status"] == "ok", res["error"]
    return (time.perf_counter() - t0) / len(runs)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=32)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--plant", default="6dof", choices=("6dof", "linear", "both"))
    ap.add_argument("--repeat", type=int, default=3, help="alternating repeats; best is kept")
    ap.add_argument("--start-method", default=None, help="default: fork if safe, else spawn")
    args = ap.parse_args(argv)
    spec = bench_spec(args.runs, args.duration, args.plant)
    print(f"cpus: {os.cpu_count()}, load average before: {os.getloadavg()}")
    print(f"campaign: {args.runs} runs of {args.duration:g} s on plant {args.plant}")
    per_run = serial(spec)
    print(f"serial in-process (warm): {per_run:.3f} s per run = {1 / per_run:.2f} runs/s")
    best: dict[int, dict[str, Any]] = {}
    capacity, ratios, exec_ratios = [], [], []
    for _ in range(args.repeat):
        capacity.append(cpu_capacity())
        pair = {}
        for workers in (1, 2):
            pair[workers] = r = one(spec, workers, args.start_method)
            if workers not in best or r["total_s"] < best[workers]["total_s"]:
                best[workers] = r
        ratios.append(pair[1]["total_s"] / pair[2]["total_s"])
        exec_ratios.append(pair[1]["execute_s"] / pair[2]["execute_s"])
    print(f"load average after: {os.getloadavg()}")
    print(
        f"{'workers':>7} {'end-to-end':>11} {'runs/s':>7} {'pool start':>10} "
        f"{'execution':>9} {'runs/s':>7} {'per run':>8}  back end (best of {args.repeat})"
    )
    for w, r in best.items():
        print(
            f"{w:>7} {r['total_s']:>9.2f} s {args.runs / r['total_s']:>7.2f} "
            f"{r['pool_start_s']:>8.2f} s {r['execute_s']:>7.2f} s "
            f"{args.runs / r['execute_s']:>7.2f} {r['run_s']:>6.3f} s  {r['backend']}"
        )
    e2e = best[1]["total_s"] / best[2]["total_s"]
    exe = best[1]["execute_s"] / best[2]["execute_s"]
    print(f"speed-up 2 vs 1 worker, best of each: end-to-end {e2e:.2f}, execution phase {exe:.2f}")
    fmt = ", ".join
    print(f"speed-up per repeat (end-to-end): {fmt(f'{r:.2f}' for r in ratios)}")
    print(f"speed-up per repeat (execution):  {fmt(f'{r:.2f}' for r in exec_ratios)}")
    print(
        "machine parallel capacity per repeat (2 busy-loop processes vs 1, ideal 2.00): "
        + fmt(f"{c:.2f}" for c in capacity)
    )
    print(
        f"median: speed-up {float(np.median(ratios)):.2f}, "
        f"capacity {float(np.median(capacity)):.2f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
