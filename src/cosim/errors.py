"""Errors that are the user's to fix: printed as one line, never a traceback."""


class CosimError(Exception):
    """A mistake in the user's input (file, JSON path, signal) with what was expected."""


class SimulationStopped(CosimError):
    """The run stopped early (a NaN/Inf signal, an FMU error); the log stays readable."""
