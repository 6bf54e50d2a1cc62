"""FMI 2.0 and 3.0 co-simulation FMUs: model descriptions, live instances, the built-in FMU build, SSP.

``model`` reads what an FMU file declares (either version, in cosim's signal types); ``instance``
drives an FMI 2.0 one over fmpy's ctypes calls and ``instance3`` an FMI 3.0 one
(``instance.open_instance`` picks); ``build`` turns the pythonfmu scripts in ``fmus/`` into cached
FMI 2.0 FMUs; ``ssp`` exports and imports SSP 1.0 archives.
"""
