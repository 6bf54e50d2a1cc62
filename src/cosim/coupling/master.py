"""Fixed-step co-simulation masters: Jacobi and Gauss-Seidel with input extrapolation.

Each communication step has two phases.

1. **Evaluate** at the communication point t_n, following the dependency
   graph's schedule (:mod:`cosim.coupling.graph`): set each instance's inputs from the
   outputs just read, then read its outputs, so direct feedthrough is exact at
   t_n.  An algebraic loop is broken at a torn input whose value is predicted
   linearly from earlier points; the mismatch is logged as
   ``master.loop_residual``.  At the start time the loop is solved (Newton).
2. **Step** every instance from t_n to t_n + h.  Inputs are given at the point
   of the step where the FMU uses them best: forces (``*.F``, ``*.M``) at
   mid-step, everything else at the step's end (second order for bodies that
   hold a force over the step and for elements that interpolate their
   kinematics), extrapolated with order 0 (hold), 1 or 2 from the values at
   t_n, t_{n-1}, t_{n-2}.  Gauss-Seidel steps instances in dependency order and
   gives later ones the fresh state outputs (x, v of a body) of earlier ones;
   Jacobi steps all on predicted inputs.  Track inputs are known functions of
   time and are given exactly.  Discrete signals (Integer, Enumeration,
   Boolean, or fed by a discrete output) are held over the step (θ = 0).

What happens where is the :mod:`cosim.coupling.plan`; this module binds it to
the live FMUs (their own ctypes functions over arrays built once, non-Real
values converted by :class:`cosim.fmi.instance.MixedBinding`) and runs it.
"""
from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from cosim.coupling import plan as _plan
from cosim.coupling.energy import EnergyMonitor
from cosim.coupling.impedance import ImpedanceCoupling
from cosim.errors import CosimError, RunInterrupted, SimulationStopped

DIVERGED = 1e100  # a signal beyond this is a run-away, not physics: the run stops like for NaN


class CouplingEnergyWarning(UserWarning):
    """A connection's coupling is creating (or destroying) more energy than the threshold allows."""
theta = _plan.theta  # kept here for callers that import it from the master


@dataclass
class RunStats:
    steps: int = 0
    wall_time: float = 0.0
    sim_time: float = 0.0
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

    @property
    def iterations_per_step(self) -> float:
        return self.iterations / max(self.steps, 1)

    @property
    def real_time_factor(self) -> float:
        return self.sim_time / self.wall_time if self.wall_time > 0 else math.inf

    @property
    def us_per_step(self) -> float:
        return 1e6 * self.wall_time / max(self.steps, 1)


def extrapolation_weights(order: int, th: np.ndarray) -> np.ndarray:
    """Weights (3, n) on the values at t_n, t_{n-1}, t_{n-2} giving the value at t_n + θh."""
    w = np.zeros((3, len(th)))
    if order == 0:
        w[0] = 1.0
    elif order == 1:
        w[0], w[1] = 1.0 + th, -th
    else:  # Newton backward differences: u + θ∇u + θ(θ+1)/2 ∇²u
        q = 0.5 * th * (th + 1.0)
        w[0], w[1], w[2] = 1.0 + th + q, -th - 2.0 * q, q
    return w


class Call(NamedTuple):
    """One evaluation op bound to its FMU: set (binding or None), the slow inputs when they changed
    (:class:`SlowInputs` or None), then get (binding or None)."""

    comp: object
    f_set: object
    sb: object
    f_get: object
    gb: object
    slow: "SlowInputs | None"


class SlowInputs:
    """A body's impedance inputs of one evaluation op: set only when their values changed (a linear
    element's K, C, B never do), which keeps most of a rail body's inputs off the FMI boundary."""

    __slots__ = ("view", "binding", "last")

    def __init__(self, view: np.ndarray, binding):
        self.view, self.binding, self.last = view, binding, None

    def changed(self) -> bool:
        now = self.view.tobytes()
        if now == self.last:
            return False
        self.last = now
        return True


class Batch(NamedTuple):
    """An :class:`cosim.coupling.plan.EvalBatch` bound: gather, sums, impedance products, calls."""

    dst: np.ndarray
    src: np.ndarray
    sum_dst: np.ndarray | None
    sum_src: np.ndarray | None
    prod: tuple | None  # (dst, b, a, dst unique): buf[dst] += buf[b] · buf[a]
    calls: list


class Step(NamedTuple):
    """A :class:`cosim.coupling.plan.StepOp` bound: set inputs, doStep, Gauss-Seidel's reads."""

    comp: object
    f_set: object
    f_step: object
    sb: object
    fresh_end: tuple | None
    fresh_mid: tuple | None
    prelim: object
    f_get: object


ENDED_BY_FMU = "fmu"  # StopFlag.name when an FMU asked to end the simulation


class _FmuEnded(Exception):
    """An FMU asked to end the simulation (FMI 3.0 terminateSimulation) at the point just logged."""

    def __init__(self, steps: int, t: float):
        super().__init__(steps, t)
        self.steps, self.t = steps, t


class StopFlag:
    """A request to stop between steps: ``name`` of the signal that asked (None: keep going)."""

    name: str | None = None


class Master:
    """Steps initialised FMU instances (``instances``: name → FmuInstance) over a time grid."""

    explicit = True  # before a step, set only the inputs that change over it
    def __init__(self, orch, instances: dict, track_source=None, logger=None, logging: bool = True):
        self.orch, self.inst, self.track, self.logger = orch, instances, track_source, logger
        self.names = list(orch.instances)
        self.algorithm = orch.algorithm
        self.order = orch.extrapolation
        self.t = orch.start_time
        self.stop = StopFlag()  # set by a signal handler: the run stops after the current step
        self.ended: tuple[str, float] | None = None  # (instance, t) of an FMU's request to end the run
        for fmu in instances.values():
            if hasattr(fmu, "on_terminate"):
                fmu.on_terminate = self._fmu_asks_to_end
        targets = [it.target for it in track_source.inputs] if track_source else []
        self.plan = _plan.build(orch, targets, logging)
        self.schedule, self.table = self.plan.schedule, self.plan.table
        self.buf = np.zeros(self.table.size)
        for s, value in self.plan.start_values.items():
            self.buf[s] = value
        self.xin = np.zeros(len(self.plan.in_slots))
        self._bind()

    # -- binding the plan to the FMUs -------------------------------------------------------
    def _bind(self) -> None:
        plan, buf = self.plan, self.buf
        self.calls = []
        self.slow = []
        for op in plan.eval_ops:
            fmu = self.inst[op.instance]
            comp, f_set, f_get, _ = fmu.raw()
            n_fast = len(op.inputs) - op.slow
            slow = None
            if op.slow:
                a = op.input_slot + n_fast
                slow = SlowInputs(buf[a:a + op.slow], fmu.bind(op.inputs[n_fast:], buf, a))
                self.slow.append(slow)
            self.calls.append(Call(comp, f_set, fmu.bind(op.inputs[:n_fast], buf, op.input_slot) if n_fast else None,
                                   f_get, fmu.bind(op.outputs, buf, op.output_slot) if op.outputs else None, slow))
        self.ops_init = self._bound(plan.init)
        self.ops_step = self._bound(plan.after_step)
        self.steps = []
        for s in plan.steps:
            fmu = self.inst[s.instance]
            comp, f_set, f_get, f_step = fmu.raw()
            n = s.changing - s.start if self.explicit else len(s.inputs)  # held inputs keep the evaluation's
            self.steps.append(Step(comp, f_set, f_step, fmu.bind(s.inputs[:n], self.xin, s.start) if n else None,
                                   (s.fresh_end.pos, s.fresh_end.slot) if s.fresh_end else None,
                                   (s.fresh_mid.pos, s.fresh_mid.slot) if s.fresh_mid else None,
                                   fmu.bind(s.prelim, buf, s.prelim_slot) if s.prelim else None, f_get))
        self.in_slots, self.theta, self.track_pos = plan.in_slots, plan.theta, plan.external_pos

    def _bound(self, batches) -> list[Batch]:
        return [Batch(b.dst, b.src, b.sum_dst, b.sum_src,
                      (b.prod_dst, b.prod_b, b.prod_a, len(set(b.prod_dst)) == len(b.prod_dst))
                      if b.prod_dst is not None else None,
                      [self.calls[k] for k in b.ops]) for b in batches]

    # -- evaluation at a communication point -----------------------------------------
    def _evaluate(self, ops) -> None:
        buf = self.buf
        for dst, srcs, sum_dst, sum_src, prod, calls in ops:
            if len(dst):
                buf[dst] = buf[srcs]
                if sum_dst is not None:
                    np.add.at(buf, sum_dst, buf[sum_src])
                if prod is not None:
                    if prod[3]:  # each force input once: a plain indexed add (np.add.at is slow)
                        buf[prod[0]] += buf[prod[1]] * buf[prod[2]]
                    else:
                        np.add.at(buf, prod[0], buf[prod[1]] * buf[prod[2]])
            for comp, f_set, sb, f_get, gb, slow in calls:
                if sb is not None and f_set(comp, sb[0], sb[1], sb[2]) > 1:
                    self._fmu_failed(comp, "fmi2SetReal")
                if slow is not None and slow.changed() and f_set(comp, *slow.binding) > 1:
                    self._fmu_failed(comp, "fmi2SetReal")
                if gb is not None and f_get(comp, gb[0], gb[1], gb[2]) > 1:
                    self._fmu_failed(comp, "fmi2GetReal")

    def forget_inputs(self) -> None:
        """After an FMU's state was restored: the next evaluation sets every slow input again."""
        for slow in self.slow:
            slow.last = None

    def covered_tears(self) -> np.ndarray:
        """Per torn input: whether impedance coupling covers it (an element's acceleration input whose
        inertance a body takes), so the loop through it is an inertance loop solved at every point."""
        imp = self.plan.impedance
        prod_a = set(imp.prod_a.tolist()) if imp else set()
        return np.array([self.table.slot[t] in prod_a for t in self.schedule.torn], dtype=bool)

    def _implied_tears(self) -> np.ndarray:
        """What the loop implies for each torn input: the sum of its sources now."""
        buf = self.buf
        return np.array([sum(buf[s] for s in srcs) for srcs in self.plan.tear_src], dtype=float)

    def ended_text(self, t_log: float) -> str:
        """Who ended the run and when (the log's last point is the communication point after it)."""
        name, t = self.ended
        at = "" if abs(t - t_log) <= 1e-9 * max(1.0, abs(t_log)) else \
            f"; the log ends at the communication point t = {t_log:.6g} s"
        return f"{name} asked to end the simulation at t = {t:.6g} s{at}"

    def _fmu_asks_to_end(self, instance: str, t: float) -> None:
        """The run ends after the current point (logged), as a finished run."""
        if self.ended is None:
            self.ended = (instance, t)
        if self.stop.name is None:  # a signal that came first keeps its say
            self.stop.name = ENDED_BY_FMU

    def _fmu_failed(self, comp, what: str):
        """A failed FMI call stops the run, naming the instance; a doStep that the FMU discarded because
        it terminated (FMI 2.0 fmi2Terminated) ends the run after this point instead."""
        for name, fmu in self.inst.items():
            if fmu.raw()[0].value == comp.value:
                if what == "fmi2DoStep" and (t_end := fmu.terminated_at()) is not None:
                    self._fmu_asks_to_end(name, t_end)
                    return
                raise SimulationStopped(f"{name}: {fmu.call_name(what)} failed at t = {self.t:.6g} s: "
                                        f"{fmu.last_message()}")
        raise SimulationStopped(f"{what} failed at t = {self.t:.6g} s")

    def _solve_initial_loops(self) -> int:
        """Newton iteration on the torn inputs (finite-difference Jacobian) at the start time."""
        n = len(self.schedule.torn)
        tears = self.buf[self.table.tear0:self.table.tear0 + n]
        it = 0
        for it in range(1, 11):
            self._evaluate(self.ops_init)
            r0 = self._implied_tears() - tears
            scale = max(1.0, float(np.max(np.abs(tears))), float(np.max(np.abs(r0 + tears))))
            if np.max(np.abs(r0)) <= 1e-12 * scale:
                break
            J = np.empty((n, n))
            base = tears.copy()
            for k in range(n):
                eps = 1e-6 * max(1.0, abs(base[k]))
                tears[:] = base
                tears[k] += eps
                self._evaluate(self.ops_init)
                J[:, k] = ((self._implied_tears() - tears) - r0) / eps
            tears[:] = base
            try:
                tears -= np.linalg.solve(J, r0)
            except np.linalg.LinAlgError:
                raise CosimError(f"algebraic loop through {', '.join(self.schedule.torn)} is singular at the "
                                 f"start time") from None
        self._evaluate(self.ops_init)
        return it

    # -- run ---------------------------------------------------------------------------
    def run(self, progress=None) -> RunStats:
        with np.errstate(all="ignore"):  # non-finite values are detected and reported by the loop
            return self._run(progress)

    def _run(self, progress=None) -> RunStats:
        t0, h, n_full, tr_at, tr_step, h_last = self._grid()  # external inputs are given exactly
        stats = RunStats(torn=list(self.schedule.torn), loops=self.schedule.loops, order=self.schedule.gs_order)
        stats.initial_loop_iterations = self._start_point(tr_at[0] if len(self.track_pos) else None)
        self.buf[self.table.iterations] = 1.0
        tears = _Tears(self, solve=self.orch.impedance) if self.schedule.torn else None
        stats.loops_solved = tears is not None and tears.solver is not None
        inputs = _InputPredictor(self.buf, self.in_slots, extrapolation_weights(self.order, self.theta))
        imp = None
        if self.plan.impedance:
            imp = ImpedanceCoupling(self.plan.impedance, self.buf, self.xin,
                                    extrapolation_weights(self.order, np.array([0.5]))[:, 0])
            imp.start()
        self.monitor = self._energy_monitor()
        log_idx = self._log_index()
        self._check_finite(t0)
        self._log_point(t0, log_idx)
        wall0 = _time.perf_counter()
        try:
            max_res = self._loop(t0, h, 0, n_full, tr_at, tr_step, inputs, tears, imp, log_idx, progress)
            if h_last:
                max_res = max(max_res, self._last_step(t0, h, n_full, h_last, tr_at, tr_step, inputs, tears, imp,
                                                       log_idx))
        except _FmuEnded as e:
            stats.ended = self.ended_text(e.t)
            return self._finish(stats, wall0, e.steps, e.t - t0, 0.0)
        except SimulationStopped as e:
            e.energy_warnings = list(self.monitor.flagged) if self.monitor is not None else []
            raise
        finally:
            if self.monitor is not None:
                stats.energy, stats.energy_warnings = self.monitor.summary(), self.monitor.flagged
        return self._finish(stats, wall0, n_full + bool(h_last), self.orch.stop_time - t0, max_res)

    def _last_step(self, t0, h, n, h_last, tr_at, tr_step, inputs, tears, imp, log_idx) -> float:
        """The step that lands on the stop time when the step size does not divide the run: the
        same step with its prediction points at t_n + θ·h_last (the history is on the grid of h)."""
        frac = h_last / h
        short = inputs.reweighted(extrapolation_weights(self.order, self.theta * frac))
        if imp is not None:
            imp.reweight(extrapolation_weights(self.order, np.array([0.5 * frac]))[:, 0])
        if self.monitor is not None:
            self.monitor.start(h_last)
        res = self._loop(t0, h, n, n + 1, tr_at, tr_step, short, tears, imp, log_idx, None, h_last)
        if (n + 1) % self.orch.decimation:
            self._log_point(self.t, log_idx)  # the stop time is always logged
        return res

    def _energy_monitor(self) -> "EnergyMonitor | None":
        sp = self.plan.energy
        if sp is None or not sp.targets:
            return None
        set_first = self.orch.gauss_seidel or self.order > 0 or bool(self.plan.impedance)
        in_pos = {}
        if set_first:
            for s in self.plan.steps:
                for k, n in enumerate(s.inputs[:s.changing - s.start]):
                    in_pos[f"{s.instance}.{n}"] = s.start + k
        mon = EnergyMonitor(sp, self.table.slot, in_pos, self.buf, self.xin, self.plan.impedance,
                            self.table.energy0, self.orch.energy_warning, self.on_energy_warning)
        mon.start(self.orch.step_size)
        return mon

    def on_energy_warning(self, element: str, t: float, ratio: float) -> None:
        """Called once per element whose coupling starts creating energy (default: a warning)."""
        import warnings

        warnings.warn(f"the coupling of {element} is creating energy: {100 * ratio:.3g} % of the energy that "
                      f"crossed it by t = {t:.6g} s, and growing (threshold {100 * self.orch.energy_warning:g} %); "
                      f"a smaller step_size or the implicit master will help", CouplingEnergyWarning, stacklevel=2)

    def _loop(self, t0, h, n_first, n_end, tr_at, tr_step, inputs: "_InputPredictor", tears: "_Tears | None",
              imp: ImpedanceCoupling | None, log_idx, progress, hs=None) -> float:
        """The stepping loop, written out (it runs once per communication step): the inputs for the
        step t → t + h, every instance's doStep, the evaluation at the new point, for the steps
        ``n_first`` to ``n_end`` − 1 of the grid (``hs``: their length when not h).  Returns the
        largest loop residual."""
        buf, xin, in_slots, steps, ops = self.buf, self.xin, self.in_slots, self.steps, self.ops_step
        ext, ext_pos = slice(self.table.external0, self.table.external0 + len(self.track_pos)), self.track_pos
        order = self.order
        # Jacobi with hold and without impedance keeps what the evaluation set
        set_first = self.orch.gauss_seidel or order > 0 or imp is not None
        rows, dense, hist, hist_flat, wrot, tmp = inputs.rows, inputs.dense, inputs.hist, inputs.flat, \
            inputs.wrot, inputs.tmp
        dot, multiply, add_reduce = np.dot, np.multiply, np.add.reduce
        evaluate, point_done, failed = self._evaluate, self._point_done, self._fmu_failed
        mon = self.monitor
        u0, max_res = rows[0], 0.0
        hs = h if hs is None else hs
        for n in range(n_first, n_end):
            t = t0 + n * h
            if set_first:
                r = n % 3
                u0 = rows[r]
                u0[:] = buf[in_slots]
                if order > 0:
                    if dense is not None:
                        dot(dense[r], hist_flat, out=xin)
                    else:
                        multiply(wrot[r], hist, out=tmp)
                        add_reduce(tmp, axis=0, out=xin)
                    if tr_step is not None:
                        xin[ext_pos] = tr_step[n]
                else:
                    xin[:] = u0
                if imp is not None:
                    imp.step_inputs(n)
            if mon is not None:
                mon.before_step()
            for comp, f_set, f_step, sb, f_end, f_mid, prelim, f_get in steps:
                if f_end is not None:
                    xin[f_end[0]] = buf[f_end[1]]
                if f_mid is not None:
                    xin[f_mid[0]] = buf[f_mid[1]] if order == 0 else 0.5 * (u0[f_mid[0]] + buf[f_mid[1]])
                if set_first and sb is not None and f_set(comp, sb[0], sb[1], sb[2]) > 1:
                    failed(comp, "fmi2SetReal")
                if f_step(comp, t, hs, 1) > 1:
                    failed(comp, "fmi2DoStep")
                if prelim is not None and f_get(comp, prelim[0], prelim[1], prelim[2]) > 1:
                    failed(comp, "fmi2GetReal")
            t = t0 + (n + 1) * h if hs == h else t + hs
            self.t = t
            if tr_at is not None:
                buf[ext] = tr_at[n + 1]
            if tears is not None:
                tears.predict()
            evaluate(ops)  # the evaluation at the new communication point
            if tears is not None:
                res = tears.settle()
                if res > max_res:
                    max_res = res
            if imp is not None:
                imp.record(n + 1)
            if mon is not None:
                mon.after_point(hs)
                if n % 10 == 9:
                    mon.check(t)
            point_done(n, t, log_idx, progress)
        return max_res

    def _point_done(self, n: int, t: float, log_idx, progress) -> None:
        """After the evaluation at a new point: the finite check, the log, progress."""
        buf = self.buf
        # NaN or Inf anywhere makes the sum of squares non-finite; a run-away beyond 1e100 makes it huge
        if not buf.dot(buf) < 1e200:
            self._check_finite(t)
        if self.stop.name is not None:  # SIGINT/SIGTERM: stop between steps, the log is finished
            self._log_point(t, log_idx)
            if self.stop.name == ENDED_BY_FMU:
                raise _FmuEnded(n + 1, t)
            raise RunInterrupted(f"interrupted by {self.stop.name} at t = {t:.6g} s", self.stop.name)
        if (n + 1) % self.orch.decimation == 0:
            self._log_point(t, log_idx)
        if progress is not None and n % 1000 == 0:
            progress(t)

    def _log_point(self, t: float, log_idx) -> None:
        if self.logger is not None:
            self.logger.write(t, self.buf[:self.table.external0] if log_idx is None else self.buf[log_idx])

    @staticmethod
    def _finish(stats: RunStats, wall0: float, n_steps: int, sim_time: float, max_res: float) -> RunStats:
        stats.wall_time = _time.perf_counter() - wall0
        stats.steps = n_steps
        stats.sim_time = sim_time
        stats.max_loop_residual = max_res
        return stats

    def _grid(self):
        """(t0, h, whole steps, external inputs at the points, at each step's use point, h_last).

        A step that does not divide the run is followed by a last step of h_last < h that lands
        on the stop time (h_last = 0: none), unless an FMU cannot change its step size."""
        orch = self.orch
        t0, t1, h = orch.start_time, orch.stop_time, orch.step_size
        n_full = int(math.floor((t1 - t0) / h + 1e-9))
        if n_full < 1:
            raise CosimError(f"{orch.path}: step_size {h} s is longer than the run {t0}–{t1} s")
        h_last = (t1 - t0) - n_full * h
        h_last = h_last if h_last > 1e-9 * h else 0.0
        if h_last:
            fixed = [n for n, info in orch.fmus.items() if not info.can_vary_step]
            if fixed:
                raise CosimError(f"{orch.path}: stop_time: the run {t0:g}–{t1:g} s is not a whole number of steps "
                                 f"of {h:g} s and {', '.join(fixed)} cannot change its step size "
                                 f"(canHandleVariableCommunicationStepSize is false); expected a stop_time of "
                                 f"{t0 + n_full * h:g} or {t0 + (n_full + 1) * h:g} s")
        tr_at = tr_step = None
        if len(self.track_pos):
            grid = t0 + h * np.arange(n_full + 1)
            if h_last:
                grid = np.append(grid, t1)
            tr_at = self.track.values(grid)
            mid = self.theta[self.track_pos] < 1.0
            tr_step = np.where(mid, self.track.values(grid[:-1] + 0.5 * np.diff(grid)), tr_at[1:])
        return t0, h, n_full, tr_at, tr_step, h_last

    def _start_point(self, track_values) -> int:
        """Consistent state at the start time: undriven inputs set once, track values, algebraic
        loops solved (Newton); returns the Newton iterations (0 without loops)."""
        buf, table = self.buf, self.table
        for i in self.names:
            reg = table.regions[i]
            if reg.end > reg.undriven:
                fmu = self.inst[i]
                comp, f_set, _, _ = fmu.raw()
                sb = fmu.bind(table.variables[i][reg.undriven - reg.start:], buf, reg.undriven)
                f_set(comp, sb[0], sb[1], sb[2])
        if track_values is not None:
            buf[table.external0:table.external0 + len(track_values)] = track_values
        iterations = 0
        if self.schedule.torn and self.orch.solve_initial_loops:
            iterations = self._solve_initial_loops()
        else:
            self._evaluate(self.ops_init)
        if self.schedule.torn:  # torn slots hold the solved values
            buf[table.tear0:table.tear0 + len(self.schedule.torn)] = self._implied_tears()
            self._evaluate(self.ops_init)
        return iterations

    # -- logging and checks ------------------------------------------------------------
    def _log_index(self):
        """Buffer indices of the logged signals, or None when everything is logged."""
        names, table = self.plan.logged, self.table
        if len(names) == table.external0:
            return None
        nm = len(table.master)
        return np.array([table.slot[n] for n in names[:-nm]] + list(range(table.n_signals, table.external0)), dtype=int)

    def logged_names(self) -> list[str]:
        return list(self.plan.logged)

    def log_groups(self) -> dict[str, list[str]]:
        groups: dict[str, list[str]] = {}
        for full in self.plan.logged:
            i, n = full.split(".", 1)
            groups.setdefault(i, []).append(n)
        return groups

    def _check_finite(self, t: float) -> None:
        buf, slot = self.buf, self.table.slot
        x = buf[: self.table.external0]  # the instances' signals and the master's (coupling energy)
        bad = ~np.isfinite(x)
        # a run-away is judged on the instances' signals: the coupling energy grows as their square
        n = self.table.n_signals
        bad[:n] |= np.abs(x[:n]) > DIVERGED
        if not bad.any():
            return
        first = None  # the first non-finite signal in evaluation order is where it started
        for op in self.schedule.ops:
            for n in op.get_outputs + op.set_inputs:
                k = slot[f"{op.instance}.{n}"]
                if bad[k]:
                    first = (f"{op.instance}.{n}", buf[k])
                    break
            if first:
                break
        if first is None:
            k = int(np.argmax(bad))
            name = self.table.name_of(k) if k < self.table.n_signals else self.table.master[k - self.table.n_signals]
            first = (name, buf[k])
        self._log_point(t, self._log_index())
        what = "non-finite" if not np.isfinite(first[1]) else f"diverging (|value| > {DIVERGED:g})"
        raise SimulationStopped(f"signal {first[0]} became {first[1]:.6g} at t = {t:.6g} s (the first {what} "
                                f"signal); the run stopped and the log holds everything up to that point")


class _InputPredictor:
    """The history of the driven inputs for their extrapolation over a step.

    A ring of rows (u_n, u_{n-1}, u_{n-2}) with the weights rotated with it; small systems use
    one dense product (cheaper than multiply + reduce: numpy call overhead)."""

    def __init__(self, buf, in_slots, W):
        nin = len(in_slots)
        self.hist = np.empty((3, nin))
        self.hist[:] = buf[in_slots]
        self.rows = [self.hist[0], self.hist[1], self.hist[2]]
        self.flat = self.hist.reshape(-1)
        self.wrot = np.empty((3, 3, nin))
        for r in range(3):
            self.wrot[r, r], self.wrot[r, (r - 1) % 3], self.wrot[r, (r - 2) % 3] = W[0], W[1], W[2]
        self.dense = [np.hstack([np.diag(self.wrot[r, j]) for j in range(3)]) for r in range(3)] \
            if nin <= 64 else None
        self.tmp = np.empty((3, nin))
        self.W = W

    def reweighted(self, W) -> "_InputPredictor":
        """The same history with other weights (a step of another length)."""
        other = object.__new__(_InputPredictor)
        other.__dict__.update(self.__dict__)
        nin = self.hist.shape[1]
        other.wrot = np.empty((3, 3, nin))
        for r in range(3):
            other.wrot[r, r], other.wrot[r, (r - 1) % 3], other.wrot[r, (r - 2) % 3] = W[0], W[1], W[2]
        other.dense = [np.hstack([np.diag(other.wrot[r, j]) for j in range(3)]) for r in range(3)] \
            if self.dense is not None else None
        other.tmp = np.empty((3, nin))
        other.W = W
        return other


class _Tears:
    """Torn inputs of algebraic loops: predicted linearly at most before each evaluation (a quadratic
    prediction amplifies the loop gain 7x, not 3x), and the mismatch afterwards.

    With ``solve`` (impedance coupling), the loop is then solved exactly where it is linear, without
    evaluating again: the sensitivity S of every signal to the torn inputs is measured once at the
    start (one evaluation per torn input), and after each evaluation the buffer moves by S·Δ with
    Δ = (I − J)⁻¹·(implied − predicted), J the loop's own rows of S.  Inertance loops are linear
    (forces b·a, accelerations F/(m + B)), so the accelerations and inerter forces at every point
    are those of the solved loop.  A loop found nonlinear at the start is only predicted."""

    def __init__(self, master: Master, solve: bool = False):
        self.buf, self.order = master.buf, master.order
        self.tear0, self.nt = master.table.tear0, len(master.schedule.torn)
        self.slot_residual = master.table.residual
        srcs = master.plan.tear_src
        self.one = [s[0] for s in srcs] if all(len(s) == 1 for s in srcs) else None
        self.srcs = srcs
        self.th1 = [float(v) for v in self.buf[self.tear0:self.tear0 + self.nt]]  # solved at the start
        self.th2 = list(self.th1)
        self.pred = self.th1
        self.solver = _LoopSolver.measure(master) if solve else None

    def _implied(self) -> list[float]:
        item = self.buf.item
        if self.one is not None:
            return [item(x) for x in self.one]
        return [sum([item(x) for x in s]) for s in self.srcs]

    def predict(self) -> None:
        self.pred = self.th1 if self.order == 0 else [2.0 * a - b for a, b in zip(self.th1, self.th2)]
        self.buf[self.tear0:self.tear0 + self.nt] = self.pred

    def settle(self) -> float:
        implied = self._implied()
        res = max([abs(a - b) for a, b in zip(implied, self.pred)])
        if self.solver is not None:
            self.solver.correct(np.subtract(implied, self.pred))
            implied = [float(v) for v in self.buf[self.tear0:self.tear0 + self.nt]]
        self.th2, self.th1 = self.th1, implied
        self.buf[self.slot_residual] = res
        return res


class _LoopSolver:
    """The linear correction of the torn inputs and of every signal that depends on them."""

    def __init__(self, buf, rows: np.ndarray, S: np.ndarray, inv: np.ndarray):
        self.buf, self.rows, self.S, self.inv = buf, rows, S, inv

    @classmethod
    def measure(cls, master: Master) -> "_LoopSolver | None":
        buf, n, t0 = master.buf, len(master.schedule.torn), master.table.tear0
        covered = master.covered_tears()
        if not covered.any():
            return None
        base = buf.copy()
        S = np.zeros((len(buf), n))
        eps = np.zeros(n)
        for k in np.flatnonzero(covered):  # one-sided differences: the loop is checked linear below
            eps[k] = 1e-4 * max(1.0, abs(base[t0 + k]))
            buf[:] = base
            buf[t0 + k] += eps[k]
            master._evaluate(master.ops_init)
            S[:, k] = (buf - base) / eps[k]
        # linear: a combined perturbation, twice as large, moves every signal as the columns predict
        buf[:] = base
        buf[t0:t0 + n] += 2.0 * eps
        master._evaluate(master.ops_init)
        moved, predicted = buf - base, S @ (2.0 * eps)
        buf[:] = base
        master._evaluate(master.ops_init)
        if not np.allclose(moved, predicted, rtol=1e-5, atol=1e-9 * max(1.0, float(np.abs(predicted).max()))):
            return None  # a nonlinear loop: predicted, not solved
        S[np.abs(S) < 1e-12 * max(1.0, float(np.abs(S).max()))] = 0.0
        J = np.array([S[s].sum(axis=0) for s in master.plan.tear_src])  # implied torn values over torn values
        try:
            inv = np.linalg.inv(np.eye(n) - J)
        except np.linalg.LinAlgError:
            return None
        rows = np.flatnonzero(np.any(S != 0.0, axis=1))
        return cls(buf, rows, S[rows], inv)

    def correct(self, residual: np.ndarray) -> None:
        self.buf[self.rows] += self.S @ (self.inv @ residual)


