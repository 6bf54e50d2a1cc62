"""Studies: everything that drives many runs (batch sweeps, optimisation, critical speed) on the local or Dask runner.

Public API:

* :func:`cosim.studies.batch.load` / :func:`cosim.studies.batch.run` — ``cosim batch BATCH.json``
* :func:`cosim.studies.optimize.run` — ``cosim optimize OPT.json``
* :func:`cosim.studies.critical_speed.search` — ``cosim critical-speed ORCH.json``
* :mod:`cosim.studies.metrics` — the metric-spec syntax (an analysis function by name on a signal)
"""
