"""The explicit loop: Jacobi, Gauss-Seidel and auto (Gauss-Seidel with impedance coupling).

Each communication step has two phases.

1. **Step** every instance from t_n to t_n + h.  Inputs are given at the point
   of the step where the FMU uses them best: forces (``*.F``, ``*.M``) at
   mid-step, everything else at the step's end (second order for bodies that
   hold a force over the step and for elements that interpolate their
   kinematics), extrapolated with order 0 (hold), 1 or 2 from the values at
   t_n, t_{n-1}, t_{n-2}.  Gauss-Seidel steps instances in dependency order and
   gives later ones the fresh state outputs (x, v of a body) of earlier ones;
   Jacobi steps all on predicted inputs.  Track inputs are known functions of
   time and are given exactly.  Discrete signals (Integer, Enumeration,
   Boolean, or fed by a discrete output) are held over the step (θ = 0).
   With impedance coupling a body's force input also gets K·Δx + C·Δv of its
   attachments (:mod:`cosim.coupling.impedance`), so it integrates its coupling.
2. **Evaluate** at the new point along the dependency graph: set each
   instance's inputs from the outputs just read, then read its outputs, so
   direct feedthrough is exact.  An algebraic loop is broken at a torn input
   predicted linearly from earlier points (the mismatch is logged as
   ``master.loop_residual``) and solved at every point where it is a linear
   inertance loop; at the start time it is solved by Newton.
"""
from __future__ import annotations

import numpy as np

from cosim.coupling.energy import EnergyMonitor
from cosim.coupling.impedance import ImpedanceCoupling
from cosim.execution.algorithms.base import Algorithm
from cosim.execution.algorithms.estimate import CouplingError
from cosim.execution.algorithms.prediction import InputPredictor, UnevenWeights, extrapolation_weights
from cosim.execution.algorithms.tears import Tears


class Explicit(Algorithm):
    """One pass per step, no rollback; the base of the three explicit schemes."""

    energy_monitor = True  # its coupling is explicit: the monitor watches the energy it creates

    def setup(self, system, grid) -> None:
        self.system, self.grid = system, grid
        self.order = self.orch.extrapolation
        self.max_res = 0.0
        self.tears = self.imp = self.monitor = None
        self._h = None  # the step length the stepper is weighted for [s]

    adaptive = True  # runs by tolerance: see try_step

    @property
    def error_order(self) -> int:
        return self.order + 1  # an extrapolation of order p misses by O(h^(p+1))

    def initialise(self) -> int:
        system, grid, orch = self.system, self.grid, self.orch
        track0 = None
        if len(system.track_pos):
            track0 = grid.track_at[0] if not grid.adaptive else grid.external.values([grid.t0])[0]
        iterations = system.start_point(track0)
        system.buf[system.table.iterations] = 1.0
        if system.schedule.torn:
            self.tears = Tears(system, self.order, solve=orch.impedance)
        self.inputs = InputPredictor(system.buf, system.in_slots, extrapolation_weights(self.order, system.theta))
        if system.plan.impedance:
            self.imp = ImpedanceCoupling(system.plan.impedance, system.buf, system.xin,
                                         extrapolation_weights(self.order, np.array([0.5]))[:, 0])
            self.imp.start()
        self.monitor = self._energy_monitor()
        if grid.adaptive:
            self._start_adaptive()
        return iterations

    def observers(self) -> list:
        return [self.monitor] if self.monitor is not None else []

    def step(self, n: int, t: float, h: float) -> bool:
        if h != self._h:
            self._stepper = self._weighted(h)
            self._h = h
        return self._stepper(n, t, h)

    def finish(self, stats) -> None:
        stats.loops_solved = self.tears is not None and self.tears.solver is not None
        stats.max_loop_residual = self.max_res

    # -- the step, written out (it runs once per communication step) ---------------------------
    def _weighted(self, h: float):
        """The step function for steps of ``h``: the predictor weighted for θ·h (the history is on
        the grid of the run's step) and everything the loop touches bound to locals."""
        frac = h / self.grid.h
        inputs, imp = self.inputs, self.imp
        if frac != 1.0:
            inputs = inputs.reweighted(extrapolation_weights(self.order, self.system.theta * frac))
            if imp is not None:
                imp.reweight(extrapolation_weights(self.order, np.array([0.5 * frac]))[:, 0])
        system, grid, tears, mon = self.system, self.grid, self.tears, self.monitor
        buf, xin, in_slots, steps, ops = system.buf, system.xin, system.in_slots, system.steps, system.ops_step
        table = system.table
        ext, ext_pos = slice(table.external0, table.external0 + len(system.track_pos)), system.track_pos
        tr_at, tr_step = grid.track_at, grid.track_step
        order = self.order
        # Jacobi with hold and without impedance keeps what the evaluation set
        set_first = self.orch.gauss_seidel or order > 0 or imp is not None
        rows, dense, hist, hist_flat, wrot, tmp = inputs.rows, inputs.dense, inputs.hist, inputs.flat, \
            inputs.wrot, inputs.tmp
        dot, multiply, add_reduce = np.dot, np.multiply, np.add.reduce
        evaluate, failed = system.evaluate, system.failed
        t_next = grid.time

        def step(n: int, t: float, hs: float) -> bool:
            u0 = rows[n % 3]
            if set_first:
                u0[:] = buf[in_slots]
                if order > 0:
                    if dense is not None:
                        dot(dense[n % 3], hist_flat, out=xin)
                    else:
                        multiply(wrot[n % 3], hist, out=tmp)
                        add_reduce(tmp, axis=0, out=xin)
                    if tr_step is not None:
                        xin[ext_pos] = tr_step[n]
                else:
                    xin[:] = u0
                if imp is not None:
                    imp.step_inputs(n)
            if mon is not None:
                mon.before_step(hs)
            for comp, f_set, f_step, sb, f_end, f_mid, prelim, f_get in steps:
                if f_end is not None:
                    xin[f_end[0]] = buf[f_end[1]]
                if f_mid is not None:
                    xin[f_mid[0]] = buf[f_mid[1]] if order == 0 else 0.5 * (u0[f_mid[0]] + buf[f_mid[1]])
                if set_first and sb is not None and f_set(comp, sb[0], sb[1], sb[2]) > 1:
                    failed(comp, "set")
                if f_step(comp, t, hs, 1) > 1:
                    failed(comp, "doStep")
                if prelim is not None and f_get(comp, prelim[0], prelim[1], prelim[2]) > 1:
                    failed(comp, "get")
            system.t = t_next(n + 1, t)
            if tr_at is not None:
                buf[ext] = tr_at[n + 1]
            if tears is not None:
                tears.predict()
            evaluate(ops)  # the evaluation at the new communication point
            if tears is not None:
                res = tears.settle()
                if res > self.max_res:
                    self.max_res = res
            if imp is not None:
                imp.record(n + 1)
            return True

        return step

    # -- steps of varying length (a run by tolerance) ----------------------------------------
    def _start_adaptive(self) -> None:
        system = self.system
        self.k, self.depth = 0, 0  # ring row of t_n; usable earlier points (0 after a breakpoint)
        self.times = [self.grid.t0] * 3  # t_n, t_{n-1}, t_{n-2} [s]
        exact = np.zeros(len(system.in_slots), dtype=bool)
        exact[system.track_pos] = True
        for s in system.steps:
            for fresh in (s.fresh_end, s.fresh_mid):
                if fresh is not None:
                    exact[fresh[0]] = True
        self.estimate = CouplingError(system, self.imp, exact, self.orch.step.tolerance)
        self.track_mid = system.theta[system.track_pos] < 1.0
        self.last = (0.0, -1)
        self._w_inputs, self._w_mid = UnevenWeights(system.theta), UnevenWeights(np.array([0.5]))

    def try_step(self, t: float, h: float, breakpoint: bool) -> float:
        system, buf, xin = self.system, self.system.buf, self.system.xin
        rows, r, imp, tears = self.inputs.rows, self.k % 3, self.imp, self.tears
        u0 = rows[r]
        u0[:] = buf[system.in_slots]
        depth = min(self.depth, self.order)
        h0, h1 = self.times[0] - self.times[1], self.times[1] - self.times[2]
        W = self._w_inputs(depth, h, h0, h1)
        np.multiply(W[0], u0, out=xin)
        if depth:
            xin += W[1] * rows[(r - 1) % 3]
            if depth > 1:
                xin += W[2] * rows[(r - 2) % 3]
        track_pos, external = system.track_pos, self.grid.external
        if len(track_pos):  # a step that ends on a jump is given the value just before it
            v = external.values([t + 0.5 * h, t + h, t + h * (1.0 - 1e-9)] if breakpoint else [t + 0.5 * h, t + h])
            xin[track_pos] = np.where(self.track_mid, v[0], v[-1])
        if imp is not None:
            imp.step_inputs_weighted(r, self._w_mid(depth, h, h0, h1)[:, 0])
        pred = xin.copy()
        if self.monitor is not None:
            self.monitor.before_step(h)
        self._step_instances(t, h, u0)
        system.t = t + h
        if len(track_pos):
            e0 = system.table.external0
            buf[e0:e0 + len(track_pos)] = v[1]
        if tears is not None:
            tears.predict(h / h0 if depth else 0.0)
        system.evaluate(system.ops_step)
        if tears is not None:
            self.max_res = max(self.max_res, tears.settle())
        if imp is not None:
            imp.record(self.k + 1)
        u_prev = rows[(r - 1) % 3] if self.depth else None
        motion = (imp.hist[(r - 1) % 3], imp.hist[r]) if imp is not None else None
        self.last = self.estimate.error(pred, u0, u_prev, h0, h, motion)
        return self.last[0]

    def _step_instances(self, t: float, h: float, u0: np.ndarray) -> None:
        """doStep every instance from t over h on the inputs in xin (Gauss-Seidel: with fresh states)."""
        system, buf, xin, order = self.system, self.system.buf, self.system.xin, self.order
        failed = system.failed
        for comp, f_set, f_step, sb, f_end, f_mid, prelim, f_get in system.steps:
            if f_end is not None:
                xin[f_end[0]] = buf[f_end[1]]
            if f_mid is not None:
                xin[f_mid[0]] = buf[f_mid[1]] if order == 0 else 0.5 * (u0[f_mid[0]] + buf[f_mid[1]])
            if sb is not None and f_set(comp, sb[0], sb[1], sb[2]) > 1:
                failed(comp, "set")
            if f_step(comp, t, h, 1) > 1:
                failed(comp, "doStep")
            if prelim is not None and f_get(comp, prelim[0], prelim[1], prelim[2]) > 1:
                failed(comp, "get")

    def worst(self) -> str:
        k = self.last[1]
        return self.estimate.names[k] if k >= 0 else ""

    def accept(self, t: float, breakpoint: bool) -> None:
        self.k += 1
        self.times = [t, self.times[0], self.times[1]]
        self.depth = 0 if breakpoint else min(self.depth + 1, 2)  # the inputs jump: history starts again
        self.estimate.update_scale()

    def save(self):
        system, imp, tears = self.system, self.imp, self.tears
        states = [(f, f.get_state()) for f in system.inst.values()]
        ring = imp.hist[(self.k + 1) % 3].copy() if imp is not None else None  # record() overwrites it
        loop = (tears.th1, tears.th2, tears.pred) if tears is not None else None
        return states, system.buf.copy(), system.t, ring, loop, self.max_res

    def restore(self, saved) -> None:
        states, buf, t, ring, loop, max_res = saved
        system = self.system
        for f, s in states:
            f.set_state(s)
        system.forget_inputs()  # the restored FMUs hold the inputs of the saved state
        system.buf[:] = buf
        system.t, self.max_res = t, max_res
        if ring is not None:
            self.imp.hist[(self.k + 1) % 3] = ring
        if loop is not None:
            self.tears.th1, self.tears.th2, self.tears.pred = loop

    def discard(self, saved) -> None:
        for f, s in saved[0]:
            f.free_state(s)

    def _energy_monitor(self) -> EnergyMonitor | None:
        system, orch = self.system, self.orch
        sp = system.plan.energy
        if sp is None or not sp.targets:
            return None
        in_pos = {}
        if orch.gauss_seidel or self.order > 0 or bool(system.plan.impedance):  # the step sets its inputs
            for s in system.plan.steps:
                for k, n in enumerate(s.inputs[:s.changing - s.start]):
                    in_pos[f"{s.instance}.{n}"] = s.start + k
        return EnergyMonitor(sp, system.table.slot, in_pos, system.buf, system.xin, system.plan.impedance,
                             system.table.energy0, orch.energy_warning)


class Jacobi(Explicit):
    name = "jacobi"
    summary = "every instance steps on predicted inputs"


class GaussSeidel(Explicit):
    name = "gauss-seidel"
    summary = "instances step in dependency order, later ones on the fresh states of earlier ones"
    gauss_seidel = True


class Auto(GaussSeidel):
    name = "auto"
    summary = "Gauss-Seidel with impedance coupling (the default)"
    impedance = True
