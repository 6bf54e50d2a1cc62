"""Orchestration generators: whole vehicles written as orchestration JSON (``cosim vehicle``).

``rail`` builds the restrained wheelset, the 002 car and trains and the 003 four-axle vehicle
from the FMUs in ``fmus/``.
"""
