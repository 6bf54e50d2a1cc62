"""FMU sources of cosim (pythonfmu slaves) and their shared physics kernel.

Each ``cosim_*.py`` script is one FMU; ``cosim_kernel`` is bundled into every
FMU at build time (``cosim build-fmus``), so the physics lives here once.
"""
