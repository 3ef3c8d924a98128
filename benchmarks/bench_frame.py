"""Per-frame cost of the closed loop against bare JSBSim, measured side by side in one run.

Prints: bare ``fdm.run()`` per frame, the closed-loop frame (read x, law, faults, linear
reference, log into preallocated arrays, write commands, ``fdm.run()``) per frame and their
ratio, for the 6-DOF alone and both plants; and a 60 s ``paper-fig`` run's wall time.
Each figure is the best of several repeats (the machine may be shared).

    python benchmarks/bench_frame.py [--scenario paper-fig-slow] [--repeats 5]
"""

from __future__ import annotations

import argparse
import platform
import time

from aftc_jsb.bundle import ModelBundle
from aftc_jsb.runner import _Loop, resolve_gains, run
from aftc_jsb.scenario import load_scenario
from aftc_jsb.streams import Envelope
from aftc_jsb.trim import restore


def bare_frame(bundle: ModelBundle, frames: int, repeats: int) -> float:
    """Best per-frame time of bare fdm.run() from the trim point (s)."""
    best = float("inf")
    for _ in range(repeats):
        sim = restore(bundle.trim_point)
        fdm_run = sim._fdm.run  # the adapter's JSBSim object: bare run(), no Python around it
        start = time.perf_counter()
        for _ in range(frames):
            fdm_run()
        best = min(best, (time.perf_counter() - start) / frames)
    return best


def loop_frame(scenario, bundle, plants, repeats: int) -> tuple[float, int]:  # noqa: ANN001
    """Best per-frame time of the closed loop (set-up excluded) and the frames run."""
    model = bundle.linear_model(scenario.linear_model)
    gains = resolve_gains(scenario, bundle) if scenario.law.kind != "none" else None
    best, count = float("inf"), 0
    for _ in range(repeats):
        loop = _Loop(scenario, bundle.trim_point, model, gains, plants, Envelope(),
                     len(scenario.input_names))
        start = time.perf_counter()
        count = loop.run()
        best = min(best, (time.perf_counter() - start) / max(count, 1))
    return best, count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenario", default="paper-fig-slow")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    bundle = ModelBundle.open("data/cvf")
    scenario = load_scenario(args.scenario)
    print(f"machine: {platform.processor() or platform.machine()}, "
          f"python {platform.python_version()}; scenario {scenario.name}")
    frames = int(round(scenario.duration_s / bundle.trim_point.dt))
    bare = bare_frame(bundle, frames, args.repeats)
    print(f"bare fdm.run():              {bare * 1e6:7.2f} us/frame")
    for plants in (("6dof",), ("6dof", "linear")):
        t, count = loop_frame(scenario, bundle, plants, args.repeats)
        print(f"closed loop {'+'.join(plants):12s}:   {t * 1e6:7.2f} us/frame "
              f"({count} frames)   ratio {t / bare:5.2f}")
    start = time.perf_counter()
    result = run(load_scenario("paper-fig"), plant="both", bundle=bundle)
    print(f"paper-fig run (both plants, incl. set-up): {time.perf_counter() - start:.2f} s "
          f"wall; terminations {result.terminations}")
    start = time.perf_counter()
    result = run(scenario, plant="both", bundle=bundle)
    print(f"{scenario.name} 60 s run (both plants, incl. set-up): "
          f"{time.perf_counter() - start:.2f} s wall")


if __name__ == "__main__":
    main()
