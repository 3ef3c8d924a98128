"""Run a scenario on the 6-DOF and the linear reference (re-exported from :mod:`aftc_jsb.loop`)."""

from aftc_jsb.loop.runner import LawInputs, RunResult, run, run_and_save, save_run

__all__ = ["LawInputs", "RunResult", "run", "run_and_save", "save_run"]
