"""Linear vs 6-DOF comparison (re-exported from :mod:`aftc_jsb.analysis.compare`)."""

from aftc_jsb.analysis.compare import compare, loop_margins, validity_envelope

__all__ = ["compare", "loop_margins", "validity_envelope"]
