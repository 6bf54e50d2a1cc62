"""Observers of an execution: called once per communication point, never per FMU.

An observer has any of

* ``started(execution)``: at the start point, evaluated and checked;
* ``point(n, t, h)``: after the evaluation at point n (time t [s]) that ends a step of h [s];
  point 0 is the start point (h = 0), which observers that write signals do not see;
* ``final_point(t)``: the run ends at this point before reaching the stop time (a signal, an FMU's
  end request, a non-finite signal): record it now;
* ``finished(stats)``: the run is over, at the stop time or early (an FMU's end request, a signal,
  a non-finite signal); add to its :class:`RunStats`.

Observers that compute signals of their own (``writes_signals = True``: the coupling energy
monitor) see a point before the finite check and the log; the rest after.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from cosim.execution.grid import log_decimation


@dataclass
class RunStats:
    """What a run did: steps, time, coupling and the energy monitor's verdict."""

    steps: int = 0
    wall_time: float = 0.0  # [s]
    sim_time: float = 0.0  # [s]
    torn: list[str] = field(default_factory=list)
    loops: list[list[str]] = field(default_factory=list)
    order: list[str] = field(default_factory=list)
    max_loop_residual: float = 0.0
    initial_loop_iterations: int = 0
    iterations: int = 0  # implicit: coupling iterations over the run
    energy: list = field(default_factory=list)  # per connection: coupling energy, crossed, ratio
    energy_warnings: list = field(default_factory=list)  # (element, t [s], ratio) as they were flagged
    loops_solved: bool = False  # inertance loops solved at every point (impedance coupling)
    ended: str = ""  # why the run ended before the stop time as a finished run (an FMU asked to)
    # a run by tolerance (cosim.execution.stepcontrol)
    tolerance: float | None = None
    rejected: int = 0  # steps redone smaller
    h_min: float = 0.0  # the smallest step taken [s]
    h_max: float = 0.0  # the largest step taken [s]
    max_error: float = 0.0  # the largest accepted step error over the tolerance
    worst: dict = field(default_factory=dict)  # input -> accepted steps on which its error was the largest
    error_sum: float = 0.0  # Σ ε·h over accepted steps [s] (mean error: error_sum / sim_time)
    pinned: str = ""  # why a run by tolerance took fixed steps
    no_rollback: str = ""  # why it could not redo a step

    def count_step(self, h: float, err: float, worst: str) -> None:
        """An accepted step of ``h`` [s] with error ``err`` over the tolerance on input ``worst``."""
        self.h_min, self.h_max = min(self.h_min, h), max(self.h_max, h)
        self.max_error = max(self.max_error, err)
        self.error_sum += err * h
        if worst:
            self.worst[worst] = self.worst.get(worst, 0) + 1

    @property
    def iterations_per_step(self) -> float:
        return self.iterations / max(self.steps, 1)

    @property
    def real_time_factor(self) -> float:
        return self.sim_time / self.wall_time if self.wall_time > 0 else math.inf

    @property
    def us_per_step(self) -> float:
        return 1e6 * self.wall_time / max(self.steps, 1)


class LogObserver:
    """Writes the logged signals to the run's log (:class:`cosim.logs.McapLog`) at every
    ``decimation``-th point, or every ``interval`` [s] (fixed steps: every so many steps; by tolerance,
    where the steps land on t0 + j·interval), at the stop time when a last short step lands on it, and
    at a point where the run ends early."""

    def __init__(self, log, decimation: int = 1, interval: float | None = None, path=None):
        self.log, self.decimation, self.interval, self.path = log, decimation, interval, path
        self.logged = -1  # the last index j of t0 + j·interval logged

    def started(self, execution) -> None:
        idx, buf = execution.log_index, execution.system.buf
        self._values = (lambda: buf[idx]) if idx is not None else \
            (lambda n=execution.system.table.external0: buf[:n])
        grid = execution.grid
        self.last = grid.n_steps if not grid.adaptive and grid.h_last else -1
        self.t_end = grid.t1 if grid.adaptive else math.inf  # a run by tolerance logs its stop time
        self.t0 = grid.t0
        if self.interval and not grid.adaptive:  # a run pinned to fixed steps
            self.decimation, self.interval = log_decimation(self.path, self.interval, grid.h), None

    def point(self, n: int, t: float, h: float) -> None:
        if self.interval:
            j = round((t - self.t0) / self.interval)
            due = j > self.logged and abs(self.t0 + j * self.interval - t) <= 1e-9 * self.interval
            if due:
                self.logged = j
        else:
            due = n % self.decimation == 0
        if due or n == self.last or t >= self.t_end:
            self.log.write(t, self._values())

    def final_point(self, t: float) -> None:
        self.log.write(t, self._values())


class ProgressObserver:
    """Calls ``progress(t)`` (e.g. :class:`cosim.progress.RunLine`) every 1000 points."""

    def __init__(self, progress):
        self.progress = progress

    def point(self, n: int, t: float, h: float) -> None:
        if n % 1000 == 1:
            self.progress(t)
