"""Every shipped scenario flies to the same bits as when its hashes were saved (slow).

The per-column SHA-256 of each shipped scenario's log (both plants and the 6-DOF's
trajectory), and of its landing for a carrier approach, were saved in
``tests/data/shipped_output_hashes.json`` before the core was restructured; a change of the
code's layout must leave them as they are. A change that is meant to alter the numbers
(a documented fix) rewrites the file, in the same commit::

    python tests/test_shipped_outputs.py --write

The hashes hold for the JSBSim, numba and numpy versions and the bundles they were saved
with; other versions skip the test (naming the difference) rather than fail it.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

HASHES = Path(__file__).resolve().parent / "data" / "shipped_output_hashes.json"


def _versions() -> dict[str, str]:
    import jsbsim
    import numba

    return {"jsbsim": jsbsim.__version__, "numba": numba.__version__, "numpy": np.__version__}


def _scenario_names() -> list[str]:
    from aftc_jsb.scenario.parse import scenarios_dir

    return sorted(p.stem for p in scenarios_dir().glob("*.toml"))


def _column_digest(values: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(values).tobytes()).hexdigest()[:16]


def flown_digests(name: str) -> dict[str, Any]:
    """The per-column digests of scenario ``name`` flown on both plants with its trajectory,
    its terminations, and its landing's digest (None without a ship)."""
    from aftc_jsb.loop.runner import run
    from aftc_jsb.scenario.parse import load_scenario

    result = run(load_scenario(name), plant="both", track=True)
    landing = result.landing
    return {
        "columns": {c: _column_digest(result.log[c].to_numpy()) for c in result.log.columns},
        "terminations": dict(result.terminations),
        "landing": None
        if landing is None
        else hashlib.sha256(json.dumps(landing, sort_keys=True).encode()).hexdigest()[:16],
    }


def _bundle_streams() -> dict[str, str]:
    from aftc_jsb.learning.bundle import ModelBundle
    from aftc_jsb.resources import bundle_dir

    data = bundle_dir().parent
    bundles = (data / "cvf", data / "cvf-carrier")
    return {d.name: ModelBundle.open(d).streams_sha256 for d in bundles}


def write() -> None:
    """Fly every shipped scenario and save its digests (the reference for the test)."""
    saved = {**_versions(), "bundles": _bundle_streams(), "scenarios": {}}
    for name in _scenario_names():
        saved["scenarios"][name] = flown_digests(name)
        print(name, saved["scenarios"][name]["terminations"], flush=True)
    HASHES.parent.mkdir(parents=True, exist_ok=True)
    HASHES.write_text(json.dumps(saved, indent=1, sort_keys=True) + "\n")


@pytest.fixture(scope="module")
def saved() -> dict[str, Any]:
    reference = json.loads(HASHES.read_text())
    here = {**_versions(), "bundles": _bundle_streams()}
    differs = {k: (reference[k], v) for k, v in here.items() if reference[k] != v}
    if differs:
        pytest.skip(f"hashes saved with other versions or bundles: {differs}")
    return reference


def test_every_shipped_scenario_has_saved_hashes(saved: dict[str, Any]) -> None:
    assert sorted(saved["scenarios"]) == _scenario_names()


@pytest.mark.slow
@pytest.mark.parametrize("name", _scenario_names())
def test_the_shipped_scenario_flies_to_the_saved_bits(name: str, saved: dict[str, Any]) -> None:
    want = saved["scenarios"][name]
    got = flown_digests(name)
    assert got["terminations"] == want["terminations"]
    assert sorted(got["columns"]) == sorted(want["columns"])
    changed = [c for c, d in want["columns"].items() if got["columns"][c] != d]
    assert not changed, f"{name}: columns changed: {changed}"
    assert got["landing"] == want["landing"]


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/test_shipped_outputs.py --write")
    write()
