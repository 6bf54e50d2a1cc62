"""The time grid of a run: fixed steps (with a last short step), or adaptive steps between breakpoints."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim.errors import CosimError

MAX_TRACK_TABLE = 4 << 30  # [bytes] the track inputs sampled on a fixed grid
MAX_STEPS = 100_000_000  # communication steps of a fixed-step run (about 2 hours at 60 µs a step)


@dataclass
class TimeGrid:
    """Communication points t_n = t0 + n·h for n ≤ ``n_full``, then the stop time when ``h_last`` > 0.

    ``track_at[n]``: the external inputs at t_n; ``track_step[n]``: at the point of step n where
    each is used (mid-step for forces, the step's end otherwise).  Both None without a track."""

    t0: float  # [s]
    t1: float  # [s]
    h: float  # [s]
    n_full: int  # whole steps of h
    h_last: float  # [s] the last, shorter step that lands on t1 (0: none)
    track_at: np.ndarray | None = None
    track_step: np.ndarray | None = None
    external: object = None  # the external inputs' values at any times: .values(times) -> (len, n)
    adaptive = False  # steps of h (the step controller's grid is AdaptiveGrid)

    @property
    def n_steps(self) -> int:
        return self.n_full + bool(self.h_last)

    def step_size(self, n: int) -> float:
        """The length of step n [s]."""
        return self.h if n < self.n_full else self.h_last

    def time(self, n: int, t_prev: float) -> float:
        """The point t_{n} after step n − 1 that started at ``t_prev`` [s]."""
        return self.t0 + n * self.h if n <= self.n_full else t_prev + self.h_last


def check_count(path, t0: float, t1: float, h: float, adaptive: bool = False, key: str | None = None) -> None:
    """Refuse a run of more than :data:`MAX_STEPS` steps of ``h`` [s] (a run by tolerance: of its largest
    step; ``key``: what ``h`` is, if not a step) over t0–t1 [s], before anything is allocated."""
    n = (t1 - t0) / h
    if n > MAX_STEPS:
        key, size = ("step.max", "at most ") if adaptive else (key or "step_size", "")
        raise CosimError(f"{path}: {key}: {n:.3g} steps of {size}{h:g} s over {t0:g}–{t1:g} s is more than the "
                         f"{MAX_STEPS:.0e} a run may take; give a larger {key} or a shorter run")


def log_decimation(path, interval: float, h: float) -> int:
    """The steps of ``h`` [s] between two logged points ``interval`` [s] apart; refused (one line) when
    the interval is not a whole number of steps."""
    k = interval / h
    n = round(k)
    if n < 1 or abs(k - n) > 1e-9 * k:
        raise CosimError(f"{path}: log.interval: {interval:g} s is not a whole number of steps of {h:g} s; give a "
                         f"multiple of the step (such as {max(n, 1) * h:g} s) or run by tolerance")
    return n


def fixed(orch, track=None, theta=None, track_pos=None) -> TimeGrid:
    """The grid of the orchestration's step size; a step that does not divide the run is followed by
    a last step of h_last < h landing on the stop time, unless an FMU cannot change its step size.
    ``track``: the external inputs (values at times), sampled on the grid at ``theta`` of each step."""
    t0, t1, h = orch.start_time, orch.stop_time, orch.step_size
    check_count(orch.path, t0, t1, h)
    n = (t1 - t0) / h
    n_full = int(math.floor(n + 1e-9))
    if n_full < 1:
        raise CosimError(f"{orch.path}: step_size {h} s is longer than the run {t0}–{t1} s")
    h_last = (t1 - t0) - n_full * h
    h_last = h_last if h_last > 1e-9 * h else 0.0
    if h_last:
        fixed_step = [n for n, info in orch.fmus.items() if not info.can_vary_step]
        if fixed_step:
            raise CosimError(f"{orch.path}: stop_time: the run {t0:g}–{t1:g} s is not a whole number of steps "
                             f"of {h:g} s and {', '.join(fixed_step)} cannot change its step size "
                             f"(canHandleVariableCommunicationStepSize is false); expected a stop_time of "
                             f"{t0 + n_full * h:g} or {t0 + (n_full + 1) * h:g} s")
    grid = TimeGrid(t0, t1, h, n_full, h_last, external=track)
    if track_pos is not None and len(track_pos):
        size = 2 * (n_full + 2) * len(track.inputs) * 8 * 2  # track_at and track_step, and one temporary each
        if size > MAX_TRACK_TABLE:
            raise CosimError(f"{orch.path}: step_size: the track's {len(track.inputs)} inputs over {n_full:.3g} steps "
                             f"of {h:g} s need {size / 2**30:.3g} GiB, more than the {MAX_TRACK_TABLE / 2**30:g} GiB "
                             f"a run may take for them; give a larger step or a shorter run")
        points = t0 + h * np.arange(n_full + 1)
        if h_last:
            points = np.append(points, t1)
        grid.track_at = track.values(points)
        mid = theta[track_pos] < 1.0
        grid.track_step = np.where(mid, track.values(points[:-1] + 0.5 * np.diff(points)), grid.track_at[1:])
    return grid


@dataclass
class AdaptiveGrid:
    """The grid of a run by tolerance: the step controller picks each step, which ends exactly on every
    ``breakpoint`` (a known discontinuity of an external input; the stop time is the last one).

    ``h``: the first step [s]; ``h_min``, ``h_max``: its bounds [s]."""

    t0: float  # [s]
    t1: float  # [s]
    h: float  # [s]
    h_min: float  # [s]
    h_max: float  # [s]
    breakpoints: np.ndarray  # [s] sorted, in (t0, t1], t1 last
    external: object = None
    log_interval: float | None = None  # [s] steps also end on t0 + j·log_interval (not discontinuities)
    track_at = None  # external inputs are evaluated at each step's own times
    track_step = None
    adaptive = True

    def next_step(self, t: float, h: float) -> tuple[float, bool]:
        """The step to take from ``t`` when the controller asks for ``h``: shortened (or stretched by up
        to 10 %) to land on the next breakpoint, halved before it to avoid a sliver; and whether the step
        ends on the breakpoint."""
        bp = self.breakpoints
        b = float(bp[np.searchsorted(bp, t + 1e-12 * max(1.0, abs(t)), side="right")]) if t < self.t1 else self.t1
        log = self.next_log_point(t)
        if log < b * (1 - 1e-12):  # a logged point comes first: land on it, but it is no discontinuity
            return self._towards(log - t, h)[0], False
        return self._towards(b - t, h)

    def _towards(self, rest: float, h: float) -> tuple[float, bool]:
        if rest <= 1.1 * h and rest <= self.h_max:
            return rest, True
        if rest < 2.0 * h:
            return 0.5 * rest, False
        return h, False

    def next_log_point(self, t: float) -> float:
        """The first point of the log grid after ``t`` [s] (inf without one)."""
        if not self.log_interval:
            return math.inf
        return self.t0 + (math.floor((t - self.t0) / self.log_interval + 1e-9) + 1) * self.log_interval


def adaptive(orch, spec, external=None) -> AdaptiveGrid:
    """The grid of a run by tolerance ``spec`` (:class:`cosim.execution.stepcontrol.StepSpec`), with the
    external inputs' discontinuities as breakpoints."""
    t0, t1 = orch.start_time, orch.stop_time
    check_count(orch.path, t0, t1, spec.max, adaptive=True)
    times = [t1]
    for part in getattr(external, "parts", []):
        if hasattr(part, "breakpoints"):
            times += [b for b in part.breakpoints() if t0 < b < t1]
    bps = np.unique(np.asarray(times, dtype=float))
    return AdaptiveGrid(t0, t1, min(spec.initial, t1 - t0), spec.min, spec.max, bps, external=external,
                        log_interval=orch.log_interval)
