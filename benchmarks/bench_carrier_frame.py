"""What the ship costs per frame: the carrier approach's frame against the same approach
without a ship, each as a ratio to bare ``fdm.run()``, measured side by side in one run.

The twin without a ship flies the same trim point, law, faults and duration (the ship's
moving glide path replaced by the trimmed path); the ship adds the hook and deck state, the
stop test and, with the air wake on, the wake and three wind-property writes per frame.
Each figure is the best of several interleaved repeats, in CPU time of this process.

    python benchmarks/bench_carrier_frame.py [--scenario carrier-nominal] [--repeats 5]
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import time

from threadpoolctl import threadpool_limits

from aftc_jsb.learning.bundle import ModelBundle
from aftc_jsb.loop.runner import prepare_loop
from aftc_jsb.plant.trim import restore
from aftc_jsb.scenario.parse import Scenario, load_scenario


def bare_frame(bundle: ModelBundle, frames: int) -> float:
    """Per-frame CPU time of bare fdm.run() from the trim point (s)."""
    sim = restore(bundle.trim_point)
    fdm_run = sim.step_function()
    start = time.process_time()
    for _ in range(frames):
        fdm_run()
    return (time.process_time() - start) / frames


def loop_frame(scenario: Scenario, bundle: ModelBundle) -> tuple[float, int]:
    """Per-frame CPU time of the 6-DOF loop (set-up excluded) and the frames flown."""
    loop = prepare_loop(scenario, bundle=bundle, plant="6dof")
    start = time.process_time()
    count = loop.run()
    return (time.process_time() - start) / max(count, 1), count


def without_ship(scenario: Scenario, bundle: ModelBundle) -> tuple[Scenario, ModelBundle]:
    """The same approach with no ship: its bundle's trim point measures dh from its path."""
    point = dataclasses.replace(bundle.trim_point, path_gamma_deg=None, path_speed_mps=0.0)
    twin = dataclasses.replace(bundle, trim_point=point)
    return dataclasses.replace(scenario, ship=None), twin


def main() -> None:
    threadpool_limits(1, user_api="blas")
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenario", default="carrier-nominal")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    bundle = ModelBundle.open(scenario.models_dir())
    plain, plain_bundle = without_ship(scenario, bundle)
    print(
        f"machine: {platform.processor() or platform.machine()}, "
        f"python {platform.python_version()}; scenario {scenario.name}"
    )
    best = {"bare": float("inf"), "ship": float("inf"), "none": float("inf")}
    frames = 0
    for _ in range(args.repeats):
        t_ship, frames = loop_frame(scenario, bundle)
        t_none, _ = loop_frame(plain, plain_bundle)  # flies the full duration
        bare = bare_frame(bundle, frames)
        best = {
            k: min(v, n) for (k, v), n in zip(best.items(), (bare, t_ship, t_none), strict=True)
        }
    r_ship, r_none = best["ship"] / best["bare"], best["none"] / best["bare"]
    print(f"bare fdm.run()      {best['bare'] * 1e6:6.2f} us/frame")
    print(f"6-DOF, no ship      {best['none'] * 1e6:6.2f} us/frame | ratio {r_none:5.2f}")
    print(f"6-DOF with the ship {best['ship'] * 1e6:6.2f} us/frame | ratio {r_ship:5.2f} "
          f"({frames} frames to the deck)")  # fmt: skip
    print(f"ship / no ship: {r_ship / r_none:5.3f} (target <= 1.10)")


if __name__ == "__main__":
    main()
