"""Benchmark of aftc_jsb.campaign: throughput (runs/s) on 1 and 2 process-pool workers and the
speed-up, measured side by side (alternating, best of --repeat) on one campaign.

Run: python benchmarks/bench_campaign.py [--runs 16] [--duration 20] [--plant 6dof]
                                         [--repeat 3] [--start-method fork|spawn|forkserver]

Reported per worker count: end to end (pool start, warm-up, runs, table; no figure), the
execution phase alone (workers already warm), and the mean time of one run inside a worker.
A serial in-process loop over the same runs gives the per-run cost without any pool. The
machine's load average is printed before and after: other processes on the machine take
cores from the workers and lower the speed-up.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from aftc_jsb.campaign import CampaignSpec, execute_run, expand, parse_spec, run_campaign, warm_up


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
            spec, tmp, workers=workers, progress=False, plot=False, start_method=start_method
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


def serial(spec: CampaignSpec) -> float:
    """Mean seconds per run, in this process, after a warm-up (no pool at all)."""
    runs = expand(spec)
    warm_up(runs[0].scenario, spec.plant)
    t0 = time.perf_counter()
    for r in runs:
        res = execute_run({"run_id": r.run_id, "scenario": r.scenario, "plant": spec.plant})
        assert res["status"] == "ok", res["error"]
    return (time.perf_counter() - t0) / len(runs)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=16)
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
    for _ in range(args.repeat):
        for workers in (1, 2):
            r = one(spec, workers, args.start_method)
            if workers not in best or r["total_s"] < best[workers]["total_s"]:
                best[workers] = r
    print(f"load average after: {os.getloadavg()}")
    print(
        f"{'workers':>7} {'end-to-end':>11} {'runs/s':>7} {'pool start':>10} "
        f"{'execution':>9} {'runs/s':>7} {'per run':>8}  back end"
    )
    for w, r in best.items():
        print(
            f"{w:>7} {r['total_s']:>9.2f} s {args.runs / r['total_s']:>7.2f} "
            f"{r['pool_start_s']:>8.2f} s {r['execute_s']:>7.2f} s "
            f"{args.runs / r['execute_s']:>7.2f} {r['run_s']:>6.3f} s  {r['backend']}"
        )
    e2e = best[1]["total_s"] / best[2]["total_s"]
    exe = best[1]["execute_s"] / best[2]["execute_s"]
    print(f"speed-up 2 vs 1 worker: end-to-end {e2e:.2f}, execution phase {exe:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
