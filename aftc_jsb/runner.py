"""Run a scenario on the 6-DOF and the linear reference, and write its files: the declared
public API for scripts (re-exported from :mod:`aftc_jsb.loop.runner` and
:mod:`aftc_jsb.analysis.run_files`; the package itself imports those, never this module)."""

from aftc_jsb.analysis.run_files import run_and_save, save_run
from aftc_jsb.loop.runner import LawInputs, RunOptions, RunResult, run

__all__ = ["LawInputs", "RunOptions", "RunResult", "run", "run_and_save", "save_run"]
