"""Error-controlled communication steps: the step specification and the step-size controller.

A run with a tolerance lets the algorithm estimate each step's coupling error (a scaled
norm ε, 1 at the tolerance: see ``Algorithm.try_step``) and the controller choose the next
step from it, as an ODE solver does.  The law is Gustafsson's PI controller (Hairer–Wanner
II IV.2; libcosim's ECCO uses the same form on energy residuals) for an error ∝ h^k:

    target_{n+1} = target_n · ϑ · ε_n^(−kI − kP) · ε_{n−1}^kP,   kI = 0.3/k, kP = 0.4/k

Measured on the 002 cars, three things shape how the step follows that target:

* **A dead band and a ladder.**  Every change of h excites the explicit coupling's fast
  modes (the wheel–rail contact) for a few steps: the error right after a change is up to
  ten times the steady one, and it also shifts units that integrate the same motion
  against each other (Kyllingstad 2025, arXiv 2512.13845).  So the step changes only when
  the target leaves [0.5, 1.5)·h, and then to the ladder h_max·(2/3)^j, whose few values
  the FMUs' exact discretisations keep (fmus/cosim_kernel/integrators.py).  The target
  accumulates the PI law's ratios meanwhile (without it a small error never grew the step:
  the 002 S2 car stayed at 0.13 ms with ε = 0.016).
* **Rejection.**  A step with ε > 1 is redone with h·max(0.2, ϑ·ε^(−1/k)) on the ladder where
  the algorithm can roll the FMUs back; after it the step does not grow.  A retry whose error
  did not fall by half is accepted: its error is the transient of the change, which a
  smaller step would only excite again (that cascade rejected 429 of 2110 steps on S1).
  When that error is also over ten times the tolerance, the step holds a jump (an FMU's own
  fixed solver step, an event): the inputs' history restarts there as at a known breakpoint
  and the controller forgets its past (the Reference FMUs' Dahlquist, whose state jumps every
  0.1 s: 659 steps over 1 s before, 261 now).
* **Hold.**  After a rejection the step does not grow back to the rejected one for 50 steps,
  and grows only when the error after growing (ε·1.5^k) is likely within the tolerance.
  On the 002 S1 car at 100 m/s over 1 s: 1072 steps, 27 rejected.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from cosim.errors import CosimError

DEFAULT_TOLERANCE = 1e-3  # relative coupling error per step (of each signal's scale)
DEFAULT_MAX_STEP = 0.01  # [s]
DEFAULT_MIN_STEP = 1e-6  # [s]
SMALLEST_STEP = 1e-9  # [s] no step.min below: the times of such steps are lost in a double's rounding
TOLERANCES = (1e-10, 1.0)  # the tolerances a run takes (below, nothing a double can resolve; above, no control)
LADDER = 1.5  # the ratio between the steps a run by tolerance takes
HOLD = 50  # accepted steps after a rejection before the step may grow back to the rejected one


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
        if not TOLERANCES[0] <= tol <= TOLERANCES[1]:
            raise CosimError(f"{where}.tolerance: expected a number from {TOLERANCES[0]:g} to {TOLERANCES[1]:g}, "
                             f"got {tol:g}")
        for key, val in (("max", h_max), ("min", h_min), ("initial", h0)):
            if not (math.isfinite(val) and val >= SMALLEST_STEP):
                raise CosimError(f"{where}.{key}: expected a finite step of at least {SMALLEST_STEP:g} s, "
                                 f"got {val:g}")
        if not h_min <= h_max:
            raise CosimError(f"{where}.min: expected at most step.max = {h_max:g} s, got {h_min:g}")
        if not h_min <= h0 <= h_max:
            raise CosimError(f"{where}.initial: expected a step from step.min = {h_min:g} to step.max = "
                             f"{h_max:g} s, got {h0:g}")
        return cls(tol, h0, h_min, h_max)


class PIController:
    """The next step from the error of the last ones.  ``k``: the power of h the error scales with."""

    def __init__(self, spec: StepSpec, k: int, safety: float = 0.9, r_min: float = 0.2, r_max: float = 2.0,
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
        self.target = None  # the step the PI law asks for [s]; the step taken follows it out of the band
        self.failed, self.since_failed = math.inf, HOLD  # the last rejected step [s], accepted steps since

    def accept(self, err: float, h: float) -> float:
        """The next step after an accepted step of ``h`` with error ``err`` (above 1: a step at the minimum,
        or one that could not be redone)."""
        if not err <= 1.0:
            self.prev = None
            return self.reject(err, h)
        err = max(err, 1e-10)
        gain = self.safety * err ** -(self.kI + self.kP) * (self.prev ** self.kP if self.prev else err ** self.kP)
        target = (self.target if self.target is not None else h) * gain  # integral action accumulates here
        target = min(max(target, h * self.r_min), h * self.r_max)
        if self.rejected:
            target = min(target, h)
        self.prev, self.rejected = err, False
        self.target = self._bounded(target)
        grow = self.target >= h * self.band_hi * (1.0 - 1e-9)
        self.since_failed += 1
        failed_recently = self.since_failed < HOLD and h * self.band_hi >= self.failed * (1.0 - 1e-9)
        if grow and (err * self.band_hi ** self.k > self.safety or failed_recently):
            self.target = h  # a rung up would most likely be rejected (again)
            return h
        if h * self.band_lo <= self.target and not grow:
            return h  # within the dead band: keep the step
        return self._rung(min(self.target, self._bounded(h * self.band_hi)) * (1.0 + 1e-9))

    def reject(self, err: float, h: float) -> float:
        """The step to retry with after a step of ``h`` with error ``err`` (> 1; inf for a run-away)."""
        r = self.r_min if not math.isfinite(err) else max(self.r_min, min(0.9, self.safety * err ** (-1.0 / self.k)))
        self.rejected = True
        self.failed, self.since_failed = h, 0
        self.target = self._rung(self._bounded(h * r))
        return self.target

    def _rung(self, h: float) -> float:
        """The largest step of the ladder h_max·(2/3)^j not above ``h`` (at least the minimum step): the
        steps a run takes come from a few values, whose discretisations the FMUs keep."""
        if h >= self.h_max:
            return self.h_max
        j = math.ceil(math.log(self.h_max / h) / math.log(LADDER) - 1e-9)
        return max(self.h_max / LADDER ** j, self.spec.min)

    def cap(self, h: float) -> None:
        """From now on no step above ``h`` [s] (not below the minimum step)."""
        self.h_max = max(min(self.h_max, h), self.spec.min)

    def _bounded(self, h: float) -> float:
        return min(max(h, self.spec.min), self.h_max)
