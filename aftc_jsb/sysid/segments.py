"""Episode boundaries of stacked streams: one function for identification and learning."""

from __future__ import annotations

from typing import Any

import numpy as np

from aftc_jsb.errors import AftcError


def episode_bounds(episodes: Any, n_frames: int) -> list[tuple[int, int]]:
    """[start, stop) of each episode (one episode when None); non-decreasing indices."""
    if episodes is None:
        return [(0, n_frames)] if n_frames else []
    ep = np.asarray(episodes)
    if ep.shape != (n_frames,) or (n_frames > 1 and np.any(np.diff(ep) < 0)):
        raise AftcError(
            f"episodes must be {n_frames} non-decreasing indices (one per frame), "
            f"got shape {ep.shape}"
        )
    if n_frames == 0:
        return []
    cuts = np.flatnonzero(np.diff(ep) != 0) + 1
    edges = [0, *cuts.tolist(), n_frames]
    return list(zip(edges[:-1], edges[1:], strict=True))
