"""Pure signal metrics (numpy arrays in, numbers out).  Uses nothing else of cosim."""
from __future__ import annotations

import numpy as np


def rms(x) -> float:
    """Root mean square of samples ``x`` (same unit as x)."""
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")


def peak(x) -> float:
    """Largest absolute value of ``x``."""
    x = np.asarray(x, dtype=float)
    return float(np.max(np.abs(x))) if x.size else float("nan")


def peak_to_peak(x) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.ptp(x)) if x.size else float("nan")
