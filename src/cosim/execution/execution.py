"""The execution of a run: the time grid, the stop flag, the checks, the observers.

The :class:`Execution` binds the plan to the FMUs (:class:`BoundSystem`), lets the algorithm
(:mod:`cosim.execution.algorithms`) take each step, and after each point checks that every
signal is finite, honours a stop request (SIGINT/SIGTERM through the :class:`StopFlag`, or an
FMU asking to end the simulation) and calls the observers (log, progress, energy monitor).
"""
from __future__ import annotations

import math
import time as _time

import numpy as np

from cosim.coupling import plan as _plan
from cosim.errors import CosimError, RunInterrupted, SimulationStopped
from cosim.execution import algorithms, grid as _grid
from cosim.execution.observers import RunStats
from cosim.execution.stepcontrol import PIController
from cosim.execution.system import BoundSystem, log_index

DIVERGED = 1e100  # a signal beyond this is a run-away, not physics: the run stops like for NaN
JUMP = 10.0  # a step error this many times the tolerance that does not fall with the step: a discontinuity
ENDED_BY_FMU = "fmu"  # StopFlag.name when an FMU asked to end the simulation


class StopFlag:
    """A request to stop between steps: ``name`` of the signal that asked (None: keep going)."""

    name: str | None = None


class _FmuEnded(Exception):
    """An FMU asked to end the simulation at the point just logged (``steps`` taken, at ``t``)."""

    def __init__(self, steps: int, t: float):
        super().__init__(steps, t)
        self.steps, self.t = steps, t


def plan_of(orch, external=None, logging: bool = True) -> _plan.Plan:
    """The orchestration's coupling plan (model descriptions only); ``external``: its track and sources."""
    targets = [it.target for it in external.inputs] if external else []
    # a run by tolerance reads every output: its error estimate weighs inputs by the elements' K, C, B
    return _plan.build(orch, targets, logging or orch.step is not None)


class Execution:
    """Steps initialised FMU instances (name → FmuInstance) over the orchestration's time grid.

    ``plan``: from :func:`plan_of` (made here when not given); ``external``: the known inputs
    (track, time sources); ``observers``: called at each point after the algorithm's own;
    ``stop``: checked at every point."""

    def __init__(self, orch, instances: dict, external=None, plan: _plan.Plan | None = None,
                 observers=(), stop: StopFlag | None = None, logging: bool = True):
        self.orch, self.instances, self.external = orch, instances, external
        self.algorithm = algorithms.get(orch.algorithm)(orch)
        self.stop = stop if stop is not None else StopFlag()
        self.ended: tuple[str, float] | None = None  # (instance, t) of an FMU's request to end the run
        for fmu in instances.values():
            if hasattr(fmu, "on_terminate"):
                fmu.on_terminate = self._fmu_asks_to_end
        self.plan = plan if plan is not None else plan_of(orch, external, logging)
        self.system = BoundSystem(orch, instances, self.plan, self.algorithm.sets_every_input,
                                  self._fmu_asks_to_end)
        self.grid = self._grid(orch, external)
        self.log_index = log_index(self.plan)
        self.observers = list(observers)
        self.algorithm.setup(self.system, self.grid)

    def _grid(self, orch, external):
        """Fixed steps, or the step controller's grid for a run by tolerance (``orch.step``)."""
        self.pinned = ""  # why a run by tolerance takes fixed steps
        if orch.step is not None:
            fixed = [n for n, info in orch.fmus.items() if not info.can_vary_step]
            if not self.algorithm.adaptive:
                raise CosimError(f"{orch.path}: step.tolerance: the {self.algorithm.name} algorithm does not "
                                 f"estimate its step error; a run by tolerance takes "
                                 f"{', '.join(n for n in algorithms.names() if algorithms.get(n).adaptive)}")
            if fixed:
                self.pinned = (f"{', '.join(fixed)} cannot change its step size (canHandleVariableCommunication"
                               f"StepSize is false): fixed steps of {orch.step_size:g} s, not by tolerance")
            else:
                return _grid.adaptive(orch, orch.step, external)
        return _grid.fixed(orch, external, self.plan.theta, self.plan.external_pos)

    def add_observer(self, observer) -> None:
        """Call ``observer`` at every point from the start (see :mod:`cosim.execution.observers`)."""
        self.observers.append(observer)

    @property
    def t(self) -> float:
        """The simulated time reached [s]."""
        return self.system.t

    # -- run ---------------------------------------------------------------------------
    def run(self) -> RunStats:
        """Initialise, step to the stop time (or an early end) and return the run's statistics."""
        with np.errstate(all="ignore"):  # non-finite values are detected and reported by the loop
            return self._run()

    def _run(self) -> RunStats:
        sched, grid = self.plan.schedule, self.grid
        stats = RunStats(torn=list(sched.torn), loops=sched.loops, order=sched.gs_order)
        stats.initial_loop_iterations = self.algorithm.initialise()
        observers = self.algorithm.observers() + self.observers
        for obs in observers:
            if hasattr(obs, "started"):
                obs.started(self)
        self._check_finite(grid.t0, observers)
        for obs in observers:  # the start point is point 0
            if hasattr(obs, "point") and not getattr(obs, "writes_signals", False):
                obs.point(0, grid.t0, 0.0)
        wall0 = _time.perf_counter()
        n = 0
        stats.pinned = self.pinned
        try:
            n = self._adaptive_loop(observers, stats) if grid.adaptive else self._loop(observers)
        except _FmuEnded as e:
            n = e.steps
            stats.ended = self._ended_text(e.t)
        except SimulationStopped as e:
            self._finish(stats, observers)
            e.energy_warnings = list(stats.energy_warnings)
            raise
        self._finish(stats, observers)
        stats.wall_time = _time.perf_counter() - wall0
        stats.steps = n
        stats.sim_time = self.system.t - grid.t0 if stats.ended else self.orch.stop_time - grid.t0
        return stats

    def _loop(self, observers) -> int:
        """Every step of the grid; returns the steps taken."""
        grid, system, stop = self.grid, self.system, self.stop
        buf = system.buf
        measure = [o.point for o in observers if getattr(o, "writes_signals", False) and hasattr(o, "point")]
        watch = [o.point for o in observers if not getattr(o, "writes_signals", False) and hasattr(o, "point")]
        step, time_of, size_of, n_full = self.algorithm.step, grid.time, grid.step_size, grid.n_full
        h = grid.h
        t = grid.t0
        h_slot = system.table.step
        buf[h_slot] = h
        for n in range(grid.n_steps):
            hs = h if n < n_full else size_of(n)
            if n == n_full:
                buf[h_slot] = hs
            if not step(n, t, hs):  # on a fixed grid a step cannot be redone smaller
                raise SimulationStopped(f"the {self.algorithm.name} algorithm rejected the step at t = {t:.6g} s "
                                        f"(h = {hs:g} s) and a fixed-step run cannot redo it")
            t = time_of(n + 1, t)
            system.t = t
            for f in measure:
                f(n + 1, t, hs)
            # NaN or Inf anywhere makes the sum of squares non-finite; a run-away beyond 1e100 makes it huge
            if not buf.dot(buf) < 1e200:
                self._check_finite(t, observers)
            if stop.name is not None:  # SIGINT/SIGTERM: stop between steps, the log is finished
                self._final_point(t, observers)
                if stop.name == ENDED_BY_FMU:
                    raise _FmuEnded(n + 1, t)
                raise RunInterrupted(f"interrupted by {stop.name} at t = {t:.6g} s", stop.name)
            for f in watch:
                f(n + 1, t, hs)
        return grid.n_steps

    def _adaptive_loop(self, observers, stats: RunStats) -> int:
        """Steps chosen by the controller (:mod:`cosim.execution.stepcontrol`) until the stop time; a step
        whose error exceeds the tolerance is redone smaller where every FMU can restore its state."""
        grid, system, stop, alg = self.grid, self.system, self.stop, self.algorithm
        spec, buf, table = self.orch.step, system.buf, system.table
        ctrl = PIController(spec, alg.error_order)
        rollback = all(info.can_get_set_state for info in self.orch.fmus.values())
        if not rollback:
            no = [n for n, info in self.orch.fmus.items() if not info.can_get_set_state]
            stats.no_rollback = f"{', '.join(no)} cannot save its state: steps are adapted, never redone"
        measure = [o.point for o in observers if getattr(o, "writes_signals", False) and hasattr(o, "point")]
        watch = [o.point for o in observers if not getattr(o, "writes_signals", False) and hasattr(o, "point")]
        shrink = [o.wants_smaller_step for o in observers if hasattr(o, "wants_smaller_step")]
        h_floor = spec.min * (1.0 + 1e-9)
        t, h, n = grid.t0, grid.h, 0
        retry = None  # (t, error) of the step just rejected
        stats.tolerance, stats.h_min, stats.h_max = spec.tolerance, math.inf, 0.0
        while t < grid.t1:
            if n + stats.rejected >= _grid.MAX_STEPS:
                raise SimulationStopped(f"the run by tolerance took {_grid.MAX_STEPS:.0e} steps (the most a run "
                                        f"may take) by t = {t:.6g} s; raise step.min or the tolerance")
            hs, at = grid.next_step(t, h)
            saved = alg.save() if rollback else None
            err = alg.try_step(t, hs, at)
            if not buf.dot(buf) < 1e200:  # a run-away or non-finite signal: the step was too long
                err = math.inf
            # a retry whose error did not fall with its step: the error is the history's (the transient a
            # change of h excites), not this step's, and a smaller step would only excite it again
            stuck = retry is not None and retry[0] == t and math.isfinite(err) and err >= 0.5 * retry[1]
            # ... and far beyond the tolerance: a jump inside the step (an FMU's own solver step or event),
            # after which the inputs' history starts again, as at a known breakpoint
            jump = stuck and err > JUMP
            if not err <= 1.0 and hs > h_floor and not stuck:
                h = ctrl.reject(err, hs)
                if saved is not None:
                    alg.restore(saved)
                    alg.discard(saved)
                    stats.rejected += 1
                    retry = (t, err)
                    continue
            else:
                h = ctrl.accept(min(err, 1.0) if stuck else err, hs)
            retry = None
            if saved is not None:
                alg.discard(saved)
            n += 1
            t = self._landed(t + hs, at)
            system.t = t
            alg.accept(t, at or jump)
            if at or jump:
                ctrl.reset()
            buf[table.step], buf[table.step_error] = hs, min(err, DIVERGED)  # (inf: judged by the check)
            stats.count_step(hs, err, alg.worst())
            for f in measure:
                f(n, t, hs)
            if not buf.dot(buf) < 1e200:
                self._diverged_note = (f" at the minimum step {spec.min:g} s of the run by tolerance" if rollback
                                       else " (a run by tolerance that cannot redo steps)")
                self._check_finite(t, observers)
            if any(w() for w in shrink):  # the energy monitor saw the coupling create energy: smaller steps
                ctrl.cap(0.5 * hs)
                h = min(h, 0.5 * hs)
            if stop.name is not None:
                self._final_point(t, observers)
                if stop.name == ENDED_BY_FMU:
                    raise _FmuEnded(n, t)
                raise RunInterrupted(f"interrupted by {stop.name} at t = {t:.6g} s", stop.name)
            for f in watch:
                f(n, t, hs)
        return n

    def _landed(self, t: float, breakpoint: bool) -> float:
        """The point a step reached: a breakpoint exactly when it ends on one."""
        if not breakpoint:
            return t
        bp = self.grid.breakpoints
        return float(bp[int(np.argmin(np.abs(bp - t)))])

    def _finish(self, stats: RunStats, observers) -> None:
        self.algorithm.finish(stats)
        for obs in observers:
            if hasattr(obs, "finished"):
                obs.finished(stats)

    @staticmethod
    def _final_point(t: float, observers) -> None:
        for obs in observers:
            if hasattr(obs, "final_point"):
                obs.final_point(t)

    # -- end requests and checks ---------------------------------------------------------
    def _fmu_asks_to_end(self, instance: str, t: float) -> None:
        """The run ends after the current point (logged), as a finished run."""
        if self.ended is None:
            self.ended = (instance, t)
        if self.stop.name is None:  # a signal that came first keeps its say
            self.stop.name = ENDED_BY_FMU

    def _ended_text(self, t_log: float) -> str:
        """Who ended the run and when (the log's last point is the communication point after it)."""
        name, t = self.ended
        at = "" if abs(t - t_log) <= 1e-9 * max(1.0, abs(t_log)) else \
            f"; the log ends at the communication point t = {t_log:.6g} s"
        return f"{name} asked to end the simulation at t = {t:.6g} s{at}"

    def _check_finite(self, t: float, observers) -> None:
        """Stop the run, naming the first signal in evaluation order that is non-finite or beyond
        ``DIVERGED``; the point is recorded first."""
        buf, table = self.system.buf, self.plan.table
        x = buf[: table.external0]  # the instances' signals and the master's (coupling energy)
        bad = ~np.isfinite(x)
        # a run-away is judged on the instances' signals: the coupling energy grows as their square
        n = table.n_signals
        bad[:n] |= np.abs(x[:n]) > DIVERGED
        if not bad.any():
            return
        first = None
        for op in self.plan.schedule.ops:
            for name in op.get_outputs + op.set_inputs:
                k = table.slot[f"{op.instance}.{name}"]
                if bad[k]:
                    first = (f"{op.instance}.{name}", buf[k])
                    break
            if first:
                break
        if first is None:
            k = int(np.argmax(bad))
            name = table.name_of(k) if k < table.n_signals else table.master[k - table.n_signals]
            first = (name, buf[k])
        self._final_point(t, observers)
        what = "non-finite" if not np.isfinite(first[1]) else f"diverging (|value| > {DIVERGED:g})"
        raise SimulationStopped(f"signal {first[0]} became {first[1]:.6g} at t = {t:.6g} s (the first {what} "
                                f"signal{self._diverged_note}); the run stopped and the log holds everything "
                                f"up to that point")

    _diverged_note = ""  # where a run by tolerance diverged
