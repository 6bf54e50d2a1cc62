"""cosim: co-simulation of vehicles with inerter-based suspensions.

Public API:

* :func:`cosim.run.simulate` — run an orchestration JSON (or SSP archive), log to MCAP
* :func:`cosim.logs.read` — read a log back as numpy arrays keyed ``<instance>.<variable>``
* :mod:`cosim.tracks` — track files and generators

Packages: ``coupling`` (masters and their plan), ``fmi`` (FMUs, build, SSP), ``logs`` (MCAP),
``tracks``, ``review`` (analysis, tables, plots, reports), ``studies`` (batch, optimisation,
critical speed), ``vehicles`` (orchestration generators).  See docs/architecture.md.
"""
__version__ = "0.1.0"
