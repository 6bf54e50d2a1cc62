"""Error-controlled communication steps: the step specification and the PI step-size controller.

A run with a tolerance lets the algorithm estimate each step's coupling error (a scaled
norm ε, 1 at the tolerance: see ``Algorithm.error``) and the controller choose the next
step from it, as an ODE solver does (Gustafsson's PI controller, Hairer–Wanner II IV.2;
libcosim's ECCO uses the same form on energy residuals):

    h_{n+1} = h_n · clamp(ϑ · ε_n^(−kI − kP) · ε_{n−1}^kP, r_min, r_max)

with kI = 0.3/k, kP = 0.4/k for an estimate that scales as h^k, r ≤ 1.5.  A step with ε > 1
is rejected and redone with h·max(0.2, ϑ·ε^(−1/k)) where the algorithm can roll the FMUs back;
after a rejection the step does not grow.  A ratio in the dead band [0.5, 1.5) keeps the
step: every change of h disturbs the coupling (a change excites the explicit coupling's
fast parasitic modes for a step or two, which the estimate then sees, and it leaves a drift
between units that integrate the same motion: Kyllingstad 2025, arXiv 2512.13845), so the
step changes rarely, and shrinks mostly by rejection.  On the 002 S1 car at 100 m/s the
band [1, 1.2) rejected 173 of 1468 steps over 1 s, [0.5, 1.5) 30 of 1300.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from cosim.errors import CosimError

DEFAULT_TOLERANCE = 1e-3  # relative coupling error per step (of each signal's scale)
DEFAULT_MAX_STEP = 0.01  # [s]
DEFAULT_MIN_STEP = 1e-6  # [s]


@dataclass(frozen=True)
class StepSpec:
    """The orchestration's ``step``: a tolerance and the bounds of the step [s] (None: fixed steps)."""

    tolerance: float
    initial: float  # [s]
    min: float  # [s]
    max: float  # [s]

    @classmethod
    def of(cls, raw: dict, step_size: float | None, where: str) -> "StepSpec":
        """From the orchestration's ``step`` object; ``step_size`` (if any) is the default first step."""
        tol = float(raw.get("tolerance", DEFAULT_TOLERANCE))
        h_max = float(raw.get("max", max(DEFAULT_MAX_STEP, step_size or 0.0)))
        h_min = float(raw.get("min", min(DEFAULT_MIN_STEP, h_max)))
        h0 = float(raw.get("initial", min(step_size or h_max / 10, h_max)))
        if not h_min <= h_max:
            raise CosimError(f"{where}.min: expected at most step.max = {h_max:g} s, got {h_min:g}")
        if not h_min <= h0 <= h_max:
            raise CosimError(f"{where}.initial: expected a step from step.min = {h_min:g} to step.max = "
                             f"{h_max:g} s, got {h0:g}")
        return cls(tol, h0, h_min, h_max)


class PIController:
    """The next step from the error of the last ones.  ``k``: the power of h the error scales with."""

    def __init__(self, spec: StepSpec, k: int, safety: float = 0.9, r_min: float = 0.2, r_max: float = 1.5,
                 band: tuple[float, float] = (0.5, 1.5)):
        self.spec, self.k, self.safety, self.r_min, self.r_max = spec, k, safety, r_min, r_max
        self.band_lo, self.band_hi = band
        self.kI, self.kP = 0.3 / k, 0.4 / k
        self.h_max = spec.max
        self.reset()

    def reset(self) -> None:
        """Forget the error history (after a discontinuity)."""
        self.prev = None
        self.rejected = False

    def accept(self, err: float, h: float) -> float:
        """The next step after an accepted step of ``h`` with error ``err`` (above 1: a step at the minimum,
        or one that could not be redone)."""
        if not err <= 1.0:
            self.prev = None
            return self.reject(err, h)
        err = max(err, 1e-10)
        gain = self.safety * err ** -(self.kI + self.kP) * (self.prev ** self.kP if self.prev else err ** self.kP)
        r = min(max(gain, self.r_min), self.r_max)
        if self.rejected:
            r = min(r, 1.0)
        elif self.band_lo <= r < self.band_hi:
            r = 1.0
        self.prev, self.rejected = err, False
        return self._bounded(h * r)

    def reject(self, err: float, h: float) -> float:
        """The step to retry with after a step of ``h`` with error ``err`` (> 1; inf for a run-away)."""
        r = self.r_min if not math.isfinite(err) else max(self.r_min, min(0.9, self.safety * err ** (-1.0 / self.k)))
        self.rejected = True
        return self._bounded(h * r)

    def cap(self, h: float) -> None:
        """From now on no step above ``h`` [s] (not below the minimum step)."""
        self.h_max = max(min(self.h_max, h), self.spec.min)

    def _bounded(self, h: float) -> float:
        return min(max(h, self.spec.min), self.h_max)
