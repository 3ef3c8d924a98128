"""Off-policy learning of the paper's gain K_t = R^-1 B^T P_t (20) from logged input/state data.

Neither A nor B is used.  The stages, one module each:

* ``data``: the interval data (dxx, Ixx, Ixu, Ix) of (19)-(21), built once from streams
  (``build_learning_data``), independent of (Q, R); ``quadrature`` computes the integrals.
* ``vi``: off-policy value iteration, Bian & Jiang, Automatica 71 (2016), from P_0 = 0.
* ``pi``: off-policy policy iteration, Jiang & Jiang, Automatica 48(10) (2012), from a
  stabilising K_0.
* ``solve``: ``learn``, which runs either one and checks the result once for both.
* ``settings``: ``LearnSettings``, the learners' stopping rules and step control.
* ``result``: ``LearnResult`` and its JSON I/O.
* ``riccati``: the weights Q, R and the model-based gain of (19)-(20) (scipy's CARE).
* ``synthetic``: exact zero-order-hold streams of a known linear plant, for tests and benchmarks.
* ``bundle``: the model bundle folder (imported on its own: ``aftc_jsb.learning.bundle``).
"""

from __future__ import annotations

from aftc_jsb.learning.data import (
    LearningData,
    build_learning_data,
    default_units,
    implied_model,
    learning_data_from_integrals,
    streams_arrays,
)
from aftc_jsb.learning.result import LearnResult, load_gain_matrix, load_json
from aftc_jsb.learning.riccati import model_based_gain, relative_gain_error, validate_weights
from aftc_jsb.learning.settings import METHODS, LearnSettings
from aftc_jsb.learning.solve import learn
from aftc_jsb.learning.svec import n_sym, phi, svec, unsvec

__all__ = [
    "METHODS",
    "LearnResult",
    "LearnSettings",
    "LearningData",
    "build_learning_data",
    "default_units",
    "implied_model",
    "learn",
    "learning_data_from_integrals",
    "load_gain_matrix",
    "load_json",
    "model_based_gain",
    "n_sym",
    "phi",
    "relative_gain_error",
    "streams_arrays",
    "svec",
    "unsvec",
    "validate_weights",
]
