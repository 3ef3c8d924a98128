"""Experiments: many runs, on the process pool or Dask (fault campaigns, the realism ladder,
the linear vs 6-DOF comparison and gain margins). Above :mod:`aftc_jsb.analysis`, which
measures and draws one run; below :mod:`aftc_jsb.pipeline` and the command line."""
