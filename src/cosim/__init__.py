"""cosim: co-simulation of vehicles with inerter-based suspensions.

Public API:

* :func:`cosim.run.simulate` — run an orchestration JSON, log to MCAP
* :func:`cosim.log.read` — read a log back as numpy arrays keyed ``<instance>.<variable>``
* :mod:`cosim.track` — track files and generators
"""
__version__ = "0.1.0"
