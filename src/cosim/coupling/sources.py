"""Time-domain input signals (force steps, constant loads, sines) and the combined external inputs.

An orchestration's ``sources`` drive inputs with known functions of time::

    "sources": {
      "rail_step":  {"to": "rail.road.z.x", "kind": "step", "value": 0.001, "at": 0.0},
      "force_step": {"to": "body.F_ext",    "kind": "step", "value": 0.0}
    }

``kind``: ``step`` (value from ``at`` [s] on, inclusive), ``constant``, or ``sine``
(value · sin(2π·frequency·(t − at)) from ``at`` on).  ``cosim run --source NAME=VALUE``
changes a source's value (0 switches it off).  Like track inputs, the master gives
them exactly at the point of the step where the FMU uses them.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class SourceInput:
    name: str
    target: str  # "instance.variable"
    kind: str
    value: float
    at: float
    frequency: float
    where: str

    def __call__(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        on = t >= self.at - 1e-12
        if self.kind == "constant":
            return np.full(t.shape, self.value)
        if self.kind == "step":
            return np.where(on, self.value, 0.0)
        return np.where(on, self.value * np.sin(2 * np.pi * self.frequency * (t - self.at)), 0.0)


class TimeSource:
    def __init__(self, inputs):
        self.inputs = list(inputs)

    def breakpoints(self) -> list[float]:
        """Times [s] at which a source switches on (a step, a sine's start)."""
        return sorted({s.at for s in self.inputs if s.kind != "constant"})

    def values(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return np.column_stack([s(t) for s in self.inputs]) if self.inputs else np.zeros((len(t), 0))


class ExternalInputs:
    """Track and time sources seen by the master as one set of known inputs."""

    def __init__(self, *parts):
        self.parts = [p for p in parts if p is not None and p.inputs]
        self.inputs = [i for p in self.parts for i in p.inputs]
        self.track_source = next((p for p in parts if p is not None and hasattr(p, "track")), None)
        self.track = self.track_source.track if self.track_source is not None else None

    def values(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if not self.parts:
            return np.zeros((len(t), 0))
        return np.hstack([p.values(t) for p in self.parts])
