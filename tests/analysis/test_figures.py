"""Figures leave matplotlib as they found it: no backend change, no pyplot figures."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from aftc_jsb.analysis.figures import figure_estimates


def test_importing_the_runner_and_compare_keeps_the_users_backend() -> None:
    code = (
        "import matplotlib; matplotlib.use('svg'); "
        "import aftc_jsb.runner, aftc_jsb.analysis.compare, aftc_jsb.analysis.figures; "
        "assert matplotlib.get_backend() == 'svg', matplotlib.get_backend()"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def test_a_figure_is_written_without_pyplot_state(tmp_path: Path) -> None:
    import matplotlib.pyplot as plt

    t = np.linspace(0, 1, 11)
    log = pd.DataFrame({"t": t, "6dof.k4_hat": t, "6dof.k5_hat": t**2})
    before = plt.get_fignums()
    path = figure_estimates(log, ["6dof"], [0.5], "test", tmp_path / "fig.png")
    assert path.read_bytes().startswith(b"\x89PNG")
    assert plt.get_fignums() == before
    assert [p.name for p in tmp_path.iterdir()] == ["fig.png"]  # no temporary left
