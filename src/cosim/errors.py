"""Errors that are the user's (or the environment's) to fix: printed as one line, never a traceback."""


def clip(text: str, n: int = 40) -> str:
    """At most ``n`` characters of what the user gave (a file's text, a value) in an error: enough
    to find it, not to flood the line or leak a file."""
    text = str(text)
    return text if len(text) <= n else text[: n - 1] + "…"


def shown(value, n: int = 40) -> str:
    """``value`` quoted as in an error message (repr), clipped to ``n`` characters."""
    return clip(repr(value), n)


class CosimError(Exception):
    """A mistake in the user's input (file, JSON path, signal) with what was expected."""


class SimulationStopped(CosimError):
    """The run stopped early (a NaN/Inf signal, an FMU error); the log stays readable."""


class RunInterrupted(SimulationStopped):
    """SIGINT or SIGTERM stopped the run between two steps; the log is finished and marked so."""

    def __init__(self, message: str, signal_name: str = "SIGINT"):
        super().__init__(message)
        self.signal_name = signal_name
