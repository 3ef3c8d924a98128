"""A parsed campaign spec expanded into its runs: the grid's product crossed with the seeded
random samples, in a deterministic order, each run's scenario built from the base."""

from __future__ import annotations

import copy
import itertools
import zlib
from typing import Any

import numpy as np

from aftc_jsb.experiments.campaign.keypaths import assign
from aftc_jsb.experiments.campaign.spec import CampaignSpec, RunSpec

__all__ = ["expand", "sample_random"]


def sample_random(spec: CampaignSpec) -> list[dict[str, Any]]:
    """The ``n`` random samples; each parameter has its own stream seeded by (seed, key path)."""
    if not spec.random:
        return [{}]
    columns = {}
    for key, dist in spec.random.items():
        rng = np.random.default_rng([spec.seed, zlib.crc32(key.encode("utf-8"))])
        columns[key] = dist.sample(rng, spec.n_random)
    return [{k: v[i] for k, v in columns.items()} for i in range(spec.n_random)]


def expand(spec: CampaignSpec) -> list[RunSpec]:
    """Every run of the campaign, in a deterministic order (grid product x random samples)."""
    points = list(itertools.product(*spec.grid.values())) if spec.grid else [()]
    samples = sample_random(spec)
    total = len(points) * len(samples)
    width = max(4, len(str(total - 1)))
    runs: list[RunSpec] = []
    for point, sample in itertools.product(points, samples):
        run_id = f"r{len(runs):0{width}d}"
        params = {**dict(zip(spec.grid, point, strict=True)), **sample}
        raw = copy.deepcopy(spec.base_raw)
        for key, value in params.items():
            for path in spec.steps[key]:
                assign(raw, path, copy.deepcopy(value))
        raw["name"] = f"{spec.name}.{run_id}"
        runs.append(RunSpec(run_id, params, raw))
    return runs
