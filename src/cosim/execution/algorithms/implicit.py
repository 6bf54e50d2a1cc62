"""Implicit coupling: every communication step iterated to convergence with state rollback.

The unknowns are the coupled inputs at the step's end, x ≈ u(t_{n+1}).  One
iteration restores every FMU to its saved state at t_n (fmi2SetFMUstate),
steps it with inputs (1 − θ)·u_n + θ·x (forces at mid-step, kinematics at the
step's end, as the explicit loop), evaluates the system at t_{n+1} along
the dependency graph with the torn inputs of algebraic loops set from x, and
reads back the coupled inputs the outputs now imply, H(x).  The step is
accepted when |H(x) − x| ≤ tolerance · scale for every input (scale: the
largest magnitude that input has had, so units do not mix); otherwise an
accelerator (:mod:`cosim.coupling.acceleration`) proposes the next x.  Algebraic
loops at the communication points are therefore solved, not lagged.

A step that does not converge in ``max_iterations`` is split into halves
down to ``min_step_size`` when the orchestration gives one, else the run stops
with the input that did not converge.  An FMU that cannot change its step size
(canHandleVariableCommunicationStepSize = false) is never split: the run stops
and names it.
"""
from __future__ import annotations

import copy
import math

import numpy as np

from cosim.coupling import acceleration
from cosim.errors import CosimError, SimulationStopped
from cosim.execution.algorithms.base import Algorithm
from cosim.execution.algorithms.estimate import CouplingError
from cosim.execution.algorithms.prediction import extrapolation_weights, uneven_weights


class Implicit(Algorithm):
    name = "implicit"
    summary = "each step iterated to convergence with FMU state rollback"
    sets_every_input = True  # every iteration sets every coupled input
    rolls_back = True

    def __init__(self, orch):
        super().__init__(orch)
        for name, info in orch.fmus.items():
            if not info.can_get_set_state:
                raise CosimError(f"{orch.path}: instances.{name}: the implicit master rolls FMUs back, but "
                                 f"{info.path.name} cannot save its state ("
                                 f"{'canGetAndSetFMUState' if info.fmi_version == '3.0' else 'canGetAndSetFMUstate'}"
                                 f" is false); "
                                 f"use algorithm 'jacobi' or 'gauss-seidel'")
        spec = orch.implicit
        self.tol = float(spec.get("tolerance", 1e-7))
        self.max_iter = int(spec.get("max_iterations", 50))
        self.min_step = spec.get("min_step_size")
        self.accel = acceleration.make(spec.get("acceleration"))
        self.order = orch.extrapolation

    def setup(self, system, grid) -> None:
        self.system, self.grid = system, grid
        in_slots, table = system.in_slots, system.table
        track = set(int(x) for x in system.track_pos)
        self.iface = np.array([k for k in range(len(in_slots)) if k not in track], dtype=int)
        self.iface_slots = in_slots[self.iface]
        slot_pos = {int(s): k for k, s in enumerate(self.iface_slots)}
        slot = table.slot
        # torn inputs take the current iterate; their slots in buf are the tear slots
        self.tear_iface = np.array([slot_pos[slot[t]] for t in system.schedule.torn], dtype=int)
        self.iface_names = sorted((n for n, s in slot.items() if s in slot_pos), key=lambda n: slot_pos[slot[n]])
        self.scale = np.full(len(self.iface), 1e-12)
        kinds: dict[str, list[int]] = {}
        for k, name in enumerate(self.iface_names):
            kinds.setdefault(name.rsplit(".", 1)[-1], []).append(k)
        self._kinds = {q: np.array(v, dtype=int) for q, v in kinds.items()}
        self._steps = [(s.comp, s.set_values, s.do_step, s.set_binding) for s in system.steps]
        self.iterations, self.max_res = 0, 0.0

    adaptive = True  # runs by tolerance: see try_step
    error_order = 2  # the step's inputs are linear in time: they miss a curved input by O(h²)

    def initialise(self) -> int:
        system, grid = self.system, self.grid
        ntr = len(system.track_pos)
        track0 = (grid.external.values([grid.t0])[0] if grid.adaptive else grid.track_at[0]) if ntr else None
        iterations = system.start_point(track0)
        self.hist = [self._iface_values() for _ in range(3)]
        self.accept_scale(self.hist[0])
        self.w = extrapolation_weights(min(self.order, 2), np.ones(len(self.iface)))
        self._w_frac = 1.0
        system.buf[system.table.residual] = 0.0
        system.buf[system.table.iterations] = 0.0
        if grid.adaptive:
            self.times, self.depth = [grid.t0] * 3, 0  # t_n, t_{n-1}, t_{n-2} [s]; usable earlier points
            self.u_prev = None  # every step input at t_{n-1}
            exact = np.zeros(len(system.in_slots), dtype=bool)
            exact[system.track_pos] = True
            self.estimate = CouplingError(system, None, exact, self.orch.step.tolerance)
            self.last = (0.0, -1)
        return iterations

    # -- steps of varying length (a run by tolerance) ----------------------------------------
    def try_step(self, t: float, h: float, breakpoint: bool) -> float:
        """The converged step's error: its inputs, linear in time over the step, against a linear
        prediction from the last two points (a predictor–corrector estimate of their curvature)."""
        system, buf, hist = self.system, self.system.buf, self.hist
        depth = min(self.depth, self.order, 2)
        h0, h1 = self.times[0] - self.times[1], self.times[1] - self.times[2]
        w = uneven_weights(depth, np.full(len(self.iface), h), h0, h1)
        u_n = buf[system.in_slots].copy()
        x0 = w[0] * hist[0] + w[1] * hist[1] + w[2] * hist[2]
        known = None
        if len(system.track_pos):  # a step that ends on a jump is given the value just before it
            end = t + h * (1.0 - 1e-9) if breakpoint else t + h
            mid = system.theta[system.track_pos] < 1.0
            v = self.grid.external.values([t + 0.5 * h, end, t + h])
            known = (np.where(mid, v[0], v[1]), v[2])
        its = self._advance(t, h, u_n, x0, known=known)
        self.iterations += its
        buf[system.table.residual] = self._last_res
        buf[system.table.iterations] = its
        self.max_res = max(self.max_res, self._last_res)
        lin = uneven_weights(1 if self.depth and self.u_prev is not None else 0, system.theta * h, h0, h1)
        pred = lin[0] * u_n + (lin[1] * self.u_prev if self.depth and self.u_prev is not None else 0.0)
        self._u_n = u_n
        self.last = self.estimate.error(pred, u_n, self.u_prev if self.depth else None, h0, h, None)
        return self.last[0]

    def worst(self) -> str:
        k = self.last[1]
        return self.estimate.names[k] if k >= 0 else ""

    def accept(self, t: float, breakpoint: bool) -> None:
        self.hist = [self._iface_values(), self.hist[0], self.hist[1]]
        self.accept_scale(self.hist[0])
        self.u_prev = self._u_n
        self.times = [t, self.times[0], self.times[1]]
        self.depth = 0 if breakpoint else min(self.depth + 1, 2)
        self.estimate.update_scale()

    def save(self):
        return (self._save(), self.system.buf.copy(), self.system.t, copy.deepcopy(self.accel), self.iterations,
                self.max_res)

    def restore(self, saved) -> None:
        states, buf, t, accel, self.iterations, self.max_res = saved
        self._restore(states)
        self.system.buf[:] = buf
        self.system.t, self.accel = t, copy.deepcopy(accel)

    def discard(self, saved) -> None:
        self._free(saved[0])

    def step(self, n: int, t: float, h: float) -> bool:
        system, grid, buf, hist = self.system, self.grid, self.system.buf, self.hist
        frac = h / grid.h
        if frac != self._w_frac:  # a step of another length: the prediction points at θ·h
            self.w = extrapolation_weights(min(self.order, 2), np.full(len(self.iface), frac))
            self._w_frac = frac
        w = self.w
        u_n = buf[system.in_slots].copy()
        x0 = w[0] * hist[0] + w[1] * hist[1] + w[2] * hist[2]
        known = (grid.track_step[n], grid.track_at[n + 1]) if len(system.track_pos) else (None, None)
        its = self._advance(t, h, u_n, x0, known=known)
        self.iterations += its
        buf[system.table.residual] = self._last_res
        buf[system.table.iterations] = its
        self.max_res = max(self.max_res, self._last_res)
        self.hist = [self._iface_values(), hist[0], hist[1]]
        self.accept_scale(self.hist[0])
        return True

    def finish(self, stats) -> None:
        stats.iterations = self.iterations
        stats.max_loop_residual = self.max_res
        stats.order = list(self.orch.instances)

    # -- one communication step ------------------------------------------------------------
    def _save(self):
        return [(f, f.get_state()) for f in self.system.inst.values()]

    def _restore(self, saved) -> None:
        for f, s in saved:
            f.set_state(s)
        self.system.forget_inputs()  # the restored FMUs hold the inputs of the saved state

    @staticmethod
    def _free(saved) -> None:
        for f, s in saved:
            f.free_state(s)

    def _attempt(self, t, h, u_n, x, track_step, track_end):
        """Iterate the step t → t + h from the saved state; returns (converged, x, iterations, residual)."""
        system = self.system
        buf, xin, theta = system.buf, system.xin, system.theta
        iface, tear_iface = self.iface, self.tear_iface
        tear0, nt = system.table.tear0, len(tear_iface)
        track_pos = system.track_pos
        ntr = len(track_pos)
        external0 = system.table.external0
        failed = system.failed
        saved = self._save()
        self.accel.start_step()
        self._step_scale = np.maximum(self.scale, np.abs(u_n[iface]))
        res = math.inf
        try:
            for k in range(1, self.max_iter + 1):
                if k > 1:
                    self._restore(saved)
                xin[iface] = (1.0 - theta[iface]) * u_n[iface] + theta[iface] * x
                if ntr:
                    xin[track_pos] = track_step
                for comp, f_set, f_step, sb in self._steps:
                    if sb is not None and f_set(comp, sb[0], sb[1], sb[2]) > 1:
                        failed(comp, "set")
                    if f_step(comp, t, h, 1) > 1:
                        failed(comp, "doStep")
                if ntr:
                    buf[external0:external0 + ntr] = track_end
                if nt:
                    buf[tear0:tear0 + nt] = x[tear_iface]
                system.evaluate(system.ops_init)
                xt = buf[self.iface_slots]
                if nt:  # a torn input holds the iterate; what the loop implies is its sources' sum
                    xt[tear_iface] = system.implied_tears()
                if not np.all(np.isfinite(xt)):
                    return False, x, k, math.inf
                sc = self._scale_now(xt)
                if k == 1:
                    acc_scale = sc  # the accelerator's scaling stays fixed within the step
                err = np.abs(xt - x) / sc
                res = float(err.max()) if err.size else 0.0
                if res <= self.tol:
                    self.accel.end_step()
                    return True, xt, k, res
                x = self.accel.next(x, xt, acc_scale)
            self._worst = self.iface_names[int(np.argmax(err))] if err.size else "?"
            self._restore(saved)
            return False, x, self.max_iter, res
        finally:
            self._free(saved)

    def _advance(self, t, h, u_n, x0, depth=0, known=None):
        """Advance t → t + h (splitting into halves when allowed); returns total iterations.
        ``known``: the track inputs for this step and at its end, when precomputed."""
        step_vals, end_vals = known if known is not None else (self._track_step(t, h), self._track_at(t + h))
        ok, x, its, res = self._attempt(t, h, u_n, x0, step_vals, end_vals)
        if ok:
            self._last_res = res
            return its
        if self.min_step is not None and h / 2 >= float(self.min_step) * (1 - 1e-12):
            fixed = [n for n, info in self.orch.fmus.items() if not info.can_vary_step]
            if fixed:
                raise SimulationStopped(
                    f"implicit step at t = {t:.6g} s (h = {h:g} s) did not converge in {self.max_iter} "
                    f"iterations and would be split, but {', '.join(map(repr, fixed))} cannot change "
                    f"its communication step size (canHandleVariableCommunicationStepSize is false); "
                    f"use a smaller step_size, raise algorithm.max_iterations or relax algorithm.tolerance")
            total = its
            total += self._advance(t, h / 2, u_n, 0.5 * (u_n[self.iface] + x0), depth + 1)
            u_mid = self.system.buf[self.system.in_slots].copy()
            total += self._advance(t + h / 2, h / 2, u_mid, self._iface_values(), depth + 1)
            return total
        worst = getattr(self, "_worst", "?")
        raise SimulationStopped(f"implicit step at t = {t:.6g} s (h = {h:g} s) did not converge in "
                                f"{self.max_iter} iterations: residual {res:.3g} × scale on {worst}; raise "
                                f"algorithm.max_iterations, relax algorithm.tolerance or allow "
                                f"algorithm.min_step_size")

    def _scale_now(self, xt: np.ndarray) -> np.ndarray:
        """Convergence scale of each coupled input: the largest of its past magnitude and its value
        now, floored at 1e-6 of the largest input of its kind (x, v, a, F …), so inputs near zero do
        not demand exactness.  Earlier iterates never enter: a run-away iterate cannot loosen it."""
        sc = np.maximum(self._step_scale, np.abs(xt))
        for idx in self._kinds.values():
            sc[idx] = np.maximum(sc[idx], 1e-6 * max(float(sc[idx].max()), 1e-300))
        return sc

    def accept_scale(self, values) -> None:
        np.maximum(self.scale, np.abs(values), out=self.scale)

    def _iface_values(self) -> np.ndarray:
        v = self.system.buf[self.iface_slots].copy()
        if len(self.tear_iface):
            v[self.tear_iface] = self.system.implied_tears()
        return v

    def _track_at(self, t):
        return self.grid.external.values([t])[0] if len(self.system.track_pos) else None

    def _track_step(self, t, h):
        if not len(self.system.track_pos):
            return None
        mid = self.system.theta[self.system.track_pos] < 1.0
        ext = self.grid.external
        return np.where(mid, ext.values([t + 0.5 * h])[0], ext.values([t + h])[0])
