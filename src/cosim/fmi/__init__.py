"""FMI 2.0 co-simulation FMUs: model descriptions, live instances, the built-in FMU build, SSP.

``model`` reads what an FMU file declares; ``instance`` drives one over fmpy's ctypes calls;
``build`` turns the pythonfmu scripts in ``fmus/`` into cached FMUs; ``ssp`` exports and imports
SSP 1.0 archives.
"""
