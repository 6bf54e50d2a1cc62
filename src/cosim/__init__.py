"""cosim: co-simulation of vehicles with inerter-based suspensions.

Public API:

* :func:`cosim.run.simulate` — run an orchestration JSON (or SSP archive), log to MCAP
* :func:`cosim.logs.read` — read a log back as numpy arrays keyed ``<instance>.<variable>``
* :mod:`cosim.tracks` — track files and generators

Packages: ``coupling`` (masters and their plan), ``fmi`` (FMUs, build, SSP), ``logs`` (MCAP),
``tracks``, ``review`` (analysis, tables, plots, reports), ``studies`` (batch, optimisation,
critical speed), ``vehicles`` (orchestration generators).  See docs/architecture.md.
"""
import os as _os
import sys as _sys

# one BLAS thread unless the environment says otherwise: a run's products are small (a body's
# 10×10 step, a few hundred signals), and BLAS threads spinning on the second core cost more than
# they save (three quarter-car runs: 1.8 s wall and 2.2 s CPU with threads, 1.6 s and 1.6 s without)
if "numpy" not in _sys.modules:
    for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        _os.environ.setdefault(_var, "1")

__version__ = "0.1.0"
