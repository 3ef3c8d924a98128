"""Per-frame cost of the closed loop against bare JSBSim, measured side by side in one run.

Prints: bare ``fdm.run()`` per frame, the closed-loop frame (read x, law, faults, linear
reference, log into preallocated arrays, write commands, ``fdm.run()``) per frame and their
ratio, for the 6-DOF alone and both plants; and a 60 s ``paper-fig`` run's wall time.
Each figure is the best of several repeats, in CPU time of this process (time.process_time),
with bare and closed-loop repeats interleaved so that both see the same machine load.

    python benchmarks/bench_frame.py [--scenario paper-fig-slow] [--repeats 5]
"""

from __future__ import annotations

import argparse
import platform
import time

from threadpoolctl import threadpool_limits

from aftc_jsb.learning.bundle import ModelBundle
from aftc_jsb.loop.runner import prepare_loop, run
from aftc_jsb.plant.trim import restore
from aftc_jsb.resources import bundle_dir
from aftc_jsb.scenario.parse import load_scenario


def bare_frame(bundle: ModelBundle, frames: int) -> float:
    """Per-frame CPU time of bare fdm.run() from the trim point (s)."""
    sim = restore(bundle.trim_point)
    fdm_run = sim.step_function()  # JSBSim's own run(), no Python around it
    start = time.process_time()
    for _ in range(frames):
        fdm_run()
    return (time.process_time() - start) / frames


def loop_frame(scenario, bundle, plants) -> tuple[float, int]:
    """Per-frame CPU time of the closed loop (set-up excluded) and the frames run."""
    plant = "both" if len(plants) == 2 else plants[0]
    loop = prepare_loop(scenario, bundle=bundle, plant=plant)
    start = time.process_time()
    count = loop.run()
    return (time.process_time() - start) / max(count, 1), count


def side_by_side(scenario, bundle, plants, repeats: int) -> tuple[float, float, int]:
    """Best bare and best closed-loop per-frame times over interleaved repeats."""
    frames = int(round(scenario.duration_s / bundle.trim_point.dt))
    bare, loop, count = float("inf"), float("inf"), 0
    for _ in range(repeats):
        bare = min(bare, bare_frame(bundle, frames))
        t, count = loop_frame(scenario, bundle, plants)
        loop = min(loop, t)
    return bare, loop, count


def main() -> None:
    threadpool_limits(1, user_api="blas")  # as run() does: no spinning OpenBLAS threads
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument(
        "--scenario",
        default="paper-fig-slow",
        help="paper-fig-slow has G(x), faults and the R switch",
    )
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    bundle = ModelBundle.open(bundle_dir())
    scenario = load_scenario(args.scenario)
    print(
        f"machine: {platform.processor() or platform.machine()}, "
        f"python {platform.python_version()}; scenario {scenario.name}"
    )
    for plants in (("6dof",), ("6dof", "linear")):
        bare, t, count = side_by_side(scenario, bundle, plants, args.repeats)
        print(
            f"bare fdm.run() {bare * 1e6:6.2f} us/frame | closed loop {'+'.join(plants):12s} "
            f"{t * 1e6:6.2f} us/frame ({count} frames) | ratio {t / bare:5.2f}"
        )
    start = time.perf_counter()
    result = run(load_scenario("paper-fig"), plant="both", bundle=bundle)
    print(
        f"paper-fig run (both plants, incl. set-up): {time.perf_counter() - start:.2f} s "
        f"wall; terminations {result.terminations}"
    )
    start = time.perf_counter()
    result = run(scenario, plant="both", bundle=bundle)
    print(
        f"{scenario.name} 60 s run (both plants, incl. set-up): "
        f"{time.perf_counter() - start:.2f} s wall"
    )


if __name__ == "__main__":
    main()
