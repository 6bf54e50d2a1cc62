"""Fixed-step co-simulation masters: Jacobi and Gauss-Seidel with input extrapolation.

Each communication step has two phases.

1. **Evaluate** at the communication point t_n, following the dependency
   graph's schedule (:mod:`cosim.graph`): set each instance's inputs from the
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

The hot loop works on one float64 buffer holding every instance's outputs
then inputs (non-Real values converted by :class:`cosim.fmu.MixedBinding`), read and written by the FMUs' own ctypes functions with arrays
built once.
"""
from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from cosim.coupling import graph as _graph
from cosim.errors import CosimError, SimulationStopped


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

    @property
    def iterations_per_step(self) -> float:
        return self.iterations / max(self.steps, 1)

    @property
    def real_time_factor(self) -> float:
        return self.sim_time / self.wall_time if self.wall_time > 0 else math.inf

    @property
    def us_per_step(self) -> float:
        return 1e6 * self.wall_time / max(self.steps, 1)


SIGNAL_TYPES = ("Real", "Integer", "Enumeration", "Boolean")  # what connections carry (String: parameters)
DIVERGED = 1e100  # a signal beyond this is a run-away, not physics: the run stops like for NaN


def theta(name: str) -> float:
    """Where in a step an input is used: forces and moments at mid-step, the rest at its end."""
    return 0.5 if name.rsplit(".", 1)[-1] in ("F", "M") else 1.0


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


class Master:
    """Steps initialised FMU instances (``instances``: name → FmuInstance) over a time grid."""

    def __init__(self, orch, instances: dict, track_source=None, logger=None):
        self.orch, self.inst, self.track, self.logger = orch, instances, track_source, logger
        self.names = list(orch.instances)
        self.algorithm = orch.algorithm
        self.order = orch.extrapolation
        self.t = orch.start_time
        self._plan()

    # -- set-up -------------------------------------------------------------------
    def _plan(self) -> None:
        orch = self.orch
        # every connectable variable: Real, and Integer / Enumeration / Boolean carried as float64
        real = {i: {n: v for n, v in orch.fmus[i].variables.items() if v.type in SIGNAL_TYPES}
                for i in self.names}
        inputs = {i: [n for n, v in real[i].items() if v.causality == "input"] for i in self.names}
        outputs = {i: [n for n, v in real[i].items() if v.causality == "output"] for i in self.names}
        depends = {i: {o: [d for d in (real[i][o].depends_on or []) if d in inputs[i]] for o in outputs[i]}
                   for i in self.names}
        sources = {c.target: c.sources for c in orch.connections}
        for c in orch.connections:
            for s in [c.target, *c.sources]:
                i, var = s.split(".", 1)
                if var not in real[i]:
                    raise CosimError(f"{orch.path}: {c.where}: {s!r} is a String variable; String "
                                     f"variables can be parameters, not connected signals")
        sched = _graph.build(self.names, inputs, outputs, depends, sources)
        if orch.order is not None:
            sched.gs_order = list(orch.order)
        self.schedule = sched
        track_inputs = self.track.inputs if self.track else []
        track_targets = {it.target for it in track_inputs}
        driven = lambda full: full in sources or full in track_targets or full in sched.torn  # noqa: E731

        # per instance: outputs in reading order, then driven inputs in setting order, then the rest
        out_order = {i: [] for i in self.names}
        in_order = {i: [] for i in self.names}
        for op in sched.ops:
            out_order[op.instance] += op.get_outputs
            in_order[op.instance] += [x for x in op.set_inputs if driven(f"{op.instance}.{x}")]
        undriven = {i: [x for x in inputs[i] if x not in in_order[i]] for i in self.names}
        slot, off, region = {}, 0, {}
        for i in self.names:
            a = off
            for n in out_order[i] + in_order[i] + undriven[i]:
                slot[f"{i}.{n}"] = off
                off += 1
            region[i] = (a, a + len(out_order[i]), a + len(out_order[i]) + len(in_order[i]), off)
        self.slot, self.region = slot, region
        self.log_names = {i: out_order[i] + in_order[i] + undriven[i] for i in self.names}
        self.n_signals = off
        self.slot_residual = off
        self.slot_iterations = off + 1
        off += 2
        self.slot_track0 = off
        off += len(track_inputs)
        self.slot_tear0 = off
        off += len(sched.torn)
        self.buf = buf = np.zeros(off)
        for i in self.names:
            given = orch.parameters(i)  # an undriven input set in the orchestration keeps that value
            for n in in_order[i] + undriven[i]:
                value = given.get(n, orch.fmus[i].variables[n].start)
                if value is not None:
                    buf[slot[f"{i}.{n}"]] = float(value)  # Boolean: True -> 1.0

        # where each driven input's value comes from (first source; sums add the rest)
        src = {}
        sums = []
        for c in orch.connections:
            src[slot[c.target]] = slot[c.sources[0]]
            sums += [(slot[c.target], slot[s]) for s in c.sources[1:]]
        for k, it in enumerate(track_inputs):
            src[slot[it.target]] = self.slot_track0 + k
        for k, t in enumerate(sched.torn):
            src[slot[t]] = self.slot_tear0 + k

        # evaluation ops, their gathers batched: a batch starts where an op reads what the batch reads
        self.eval_ops = []
        in_cur = {i: region[i][1] for i in self.names}
        out_cur = {i: region[i][0] for i in self.names}
        self.first_read = {}
        for op in sched.ops:
            fmu = self.inst[op.instance]
            comp, f_set, f_get, _ = fmu.raw()
            ins = [x for x in op.set_inputs if driven(f"{op.instance}.{x}")]
            a, c = in_cur[op.instance], out_cur[op.instance]
            in_cur[op.instance] += len(ins)
            out_cur[op.instance] += len(op.get_outputs)
            sb = fmu.bind(ins, buf, a) if ins else None
            gb = fmu.bind(op.get_outputs, buf, c) if op.get_outputs else None
            self.eval_ops.append({"instance": op.instance, "comp": comp, "set": f_set, "get": f_get, "sb": sb,
                                  "gb": gb, "dst": list(range(a, a + len(ins))),
                                  "reads": set(range(c, c + len(op.get_outputs))), "outputs": op.get_outputs})
            if op.instance not in self.first_read and op.get_outputs:
                self.first_read[op.instance] = (op.get_outputs, c)
        self.src, self.sums = src, sums

        # stepping: every driven input, instance by instance
        self.in_slots = np.array([s for i in self.names for s in range(region[i][1], region[i][2])], dtype=int)
        in_full = [f"{i}.{n}" for i in self.names for n in in_order[i]]
        self.held = {f for f in in_full if self._discrete(f, sources)}
        # θ = 0: a discrete signal is held over the step by every master and extrapolation order
        self.theta = np.array([0.0 if f in self.held else theta(f) for f in in_full])
        self.xin = np.zeros(len(self.in_slots))
        self.step_ops = {}
        pos = 0
        for i in self.names:
            fmu = self.inst[i]
            comp, f_set, f_get, f_step = fmu.raw()
            n = len(in_order[i])
            self.step_ops[i] = {"comp": comp, "set": f_set, "step": f_step, "get": f_get,
                                "sb": fmu.bind(in_order[i], self.xin, pos) if n else None, "pos": (pos, pos + n)}
            pos += n
        in_pos = {int(s): k for k, s in enumerate(self.in_slots)}
        self.track_pos = np.array([in_pos[slot[it.target]] for it in track_inputs], dtype=int)

        # Gauss-Seidel: fresh state outputs of instances stepped earlier, read right after their step
        self.gs_skip = set()
        if self.algorithm == "gauss-seidel":
            stepped = set()
            consumed = {s for c in orch.connections for s in c.sources}
            ends, order = {}, sched.gs_order
            for i in order:
                fresh = []
                for n in in_order[i]:
                    srcs = sources.get(f"{i}.{n}", [])
                    if len(srcs) == 1:
                        j, var = srcs[0].split(".", 1)
                        if j in stepped and var in sched.state_outputs[j]:
                            fresh.append((in_pos[slot[f"{i}.{n}"]], slot[srcs[0]], j))
                ends[i] = [f for f in fresh if self.theta[f[0]] == 1.0]
                mid = [f for f in fresh if 0.0 < self.theta[f[0]] < 1.0]
                self.step_ops[i]["fresh_mid"] = (np.array([f[0] for f in mid], int), np.array([f[1] for f in mid], int))
                stepped.add(i)
            # one gather serves every later instance whose fresh sources have already stepped
            for k, i in enumerate(order):
                merged = list(ends[i])
                if merged:
                    before = set(order[:k])
                    for j in order[k + 1:]:
                        merged += [f for f in ends[j] if f[2] in before]
                        ends[j] = [f for f in ends[j] if f[2] not in before]
                self.step_ops[i]["fresh_end"] = (np.array([f[0] for f in merged], int),
                                                 np.array([f[1] for f in merged], int))
            for i in order:
                outs, c0 = self.first_read.get(i, ([], 0))
                prelim = [o for o in outs if o in sched.state_outputs[i]]
                assert outs[:len(prelim)] == prelim  # the schedule puts state outputs first
                self.step_ops[i]["prelim"] = None
                if any(f"{i}.{o}" in consumed for o in prelim):
                    self.step_ops[i]["prelim"] = self.inst[i].bind(prelim, buf, c0)
                    # state outputs read after the step need no second read at the point
                    first = next(k for k, e in enumerate(self.eval_ops) if e["instance"] == i)
                    e = self.eval_ops[first]
                    if e["sb"] is None and len(prelim) == len(e["outputs"]):
                        self.gs_skip.add(first)
        self.ops_init = self._compile(set())
        self.ops_step = self._compile(self.gs_skip)
        self.tear_src = np.array([src_list[0] for src_list in
                                  ([slot[s] for s in sources[t]] for t in sched.torn)], dtype=int)
        self.tear_sums = [(k, slot[s]) for k, t in enumerate(sched.torn) for s in sources[t][1:]]

    def _discrete(self, full: str, sources: dict) -> bool:
        """An input that is not Real, or is fed by a discrete or non-Real output: it changes only
        at events, so extrapolating it would invent values between them."""
        i, n = full.split(".", 1)
        v = self.orch.fmus[i].variables[n]
        if v.type != "Real" or v.variability == "discrete":
            return True
        for s in sources.get(full, []):
            j, m = s.split(".", 1)
            w = self.orch.fmus[j].variables[m]
            if w.type != "Real" or w.variability == "discrete":
                return True
        return False

    def _compile(self, skip: set) -> list:
        """Evaluation as a list of (gather dst, gather src, sums, [(comp, set, sb, get, gb)…])."""
        batches, cur, reads = [], None, set()
        for k, e in enumerate(self.eval_ops):
            if k in skip:
                continue
            srcs = {self.src[d] for d in e["dst"]}
            if cur is None or srcs & reads:
                cur = {"dst": [], "calls": []}
                batches.append(cur)
                reads = set()
            cur["dst"] += e["dst"]
            cur["calls"].append((e["comp"], e["set"], e["sb"], e["get"], e["gb"]))
            reads |= e["reads"]
        out = []
        for b in batches:
            dst = np.array(b["dst"], dtype=int)
            srcs = np.array([self.src[d] for d in b["dst"]], dtype=int)
            sd = [(d, s) for d, s in self.sums if d in set(b["dst"])]
            out.append((dst, srcs, (np.array([d for d, _ in sd], int), np.array([s for _, s in sd], int))
                        if sd else None, b["calls"]))
        return out

    # -- evaluation at a communication point -----------------------------------------
    def _evaluate(self, ops) -> None:
        buf = self.buf
        for dst, srcs, sums, calls in ops:
            if len(dst):
                buf[dst] = buf[srcs]
                if sums is not None:
                    np.add.at(buf, sums[0], buf[sums[1]])
            for comp, f_set, sb, f_get, gb in calls:
                if sb is not None and f_set(comp, sb[0], sb[1], sb[2]) > 1:
                    self._fmu_failed(comp, "fmi2SetReal")
                if gb is not None and f_get(comp, gb[0], gb[1], gb[2]) > 1:
                    self._fmu_failed(comp, "fmi2GetReal")

    def _implied_tears(self) -> np.ndarray:
        v = self.buf[self.tear_src]
        for k, s in self.tear_sums:
            v[k] += self.buf[s]
        return v

    def _fmu_failed(self, comp, what: str):
        for name, fmu in self.inst.items():
            if fmu.raw()[0].value == comp.value:
                raise SimulationStopped(f"{name}: {what} failed at t = {self.t:.6g} s: {fmu.last_message()}")
        raise SimulationStopped(f"{what} failed at t = {self.t:.6g} s")

    def _solve_initial_loops(self) -> int:
        """Newton iteration on the torn inputs (finite-difference Jacobian) at the start time."""
        n = len(self.schedule.torn)
        tears = self.buf[self.slot_tear0:self.slot_tear0 + n]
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
        t0, h, n_steps, tr_at, tr_step = self._grid()  # external inputs are given exactly
        stats = RunStats(torn=list(self.schedule.torn), loops=self.schedule.loops, order=self.schedule.gs_order)
        buf, xin = self.buf, self.xin
        ntr = len(self.track_pos)
        tr0, tear0, nt = self.slot_track0, self.slot_tear0, len(self.schedule.torn)
        order, gs = self.order, self.algorithm == "gauss-seidel"
        log_idx = self._log_index()
        in_slots, track_pos = self.in_slots, self.track_pos
        W = extrapolation_weights(order, self.theta)
        w0, w1, w2 = W[0], W[1], W[2]

        stats.initial_loop_iterations = self._start_point(tr_at[0] if ntr else None)
        buf[self.slot_iterations] = 1.0
        tear_srcs = [[int(x) for x in [self.tear_src[k]] + [s for kk, s in self.tear_sums if kk == k]]
                     for k in range(nt)]
        item = buf.item
        tear_one = [srcs[0] for srcs in tear_srcs] if all(len(x) == 1 for x in tear_srcs) else None
        if nt:
            th1 = [sum(item(x) for x in srcs) for srcs in tear_srcs]
            th2 = list(th1)
            buf[tear0:tear0 + nt] = th1
            self._evaluate(self.ops_init)
        # input history as a ring of rows (u_n, u_{n-1}, u_{n-2}) and the weights rotated with it
        nin = len(in_slots)
        hist = np.empty((3, nin))
        hist[:] = buf[in_slots]
        wrot = np.empty((3, 3, nin))
        for r in range(3):
            wrot[r, r], wrot[r, (r - 1) % 3], wrot[r, (r - 2) % 3] = w0, w1, w2
        tmp = np.empty((3, nin))
        rows = [hist[0], hist[1], hist[2]]
        hist_flat = hist.reshape(-1)
        # small systems: one dense product is cheaper than multiply + reduce (numpy call overhead)
        dense = [np.hstack([np.diag(wrot[r, j]) for j in range(3)]) for r in range(3)] if nin <= 64 else None
        self._check_finite(t0)
        self._log_point(t0, log_idx)

        names_order = self.schedule.gs_order if gs else self.names
        steps = []
        for i in names_order:
            s = self.step_ops[i]
            fe, fm = s.get("fresh_end"), s.get("fresh_mid")
            steps.append((s["comp"], s["set"], s["step"], s["sb"],
                          fe if fe is not None and len(fe[0]) else None,
                          fm if fm is not None and len(fm[0]) else None, s.get("prelim"), s["get"]))
        ops = self.ops_step
        max_res = 0.0
        set_before_step = gs or order > 0
        extrapolate = order > 0
        t = t0
        dot, multiply, add_reduce = np.dot, np.multiply, np.add.reduce
        wall0 = _time.perf_counter()
        for n in range(n_steps):
            # inputs for the step t -> t + h (Jacobi with hold keeps what the evaluation set)
            if set_before_step:
                r = n % 3
                u0 = rows[r]
                u0[:] = buf[in_slots]
                if extrapolate:
                    if dense is not None:
                        dot(dense[r], hist_flat, out=xin)
                    else:
                        multiply(wrot[r], hist, out=tmp)
                        add_reduce(tmp, axis=0, out=xin)
                    if ntr:
                        xin[track_pos] = tr_step[n]
                else:
                    xin[:] = u0
            for comp, f_set, f_step, sb, f_end, f_mid, prelim, f_get in steps:
                if f_end is not None:
                    xin[f_end[0]] = buf[f_end[1]]
                if f_mid is not None:
                    xin[f_mid[0]] = buf[f_mid[1]] if order == 0 else 0.5 * (u0[f_mid[0]] + buf[f_mid[1]])
                if set_before_step and sb is not None and f_set(comp, sb[0], sb[1], sb[2]) > 1:
                    self._fmu_failed(comp, "fmi2SetReal")
                if f_step(comp, t, h, 1) > 1:
                    self._fmu_failed(comp, "fmi2DoStep")
                if prelim is not None and f_get(comp, prelim[0], prelim[1], prelim[2]) > 1:
                    self._fmu_failed(comp, "fmi2GetReal")
            t = t0 + (n + 1) * h
            self.t = t
            # evaluation at the new communication point
            if ntr:
                buf[tr0:tr0 + ntr] = tr_at[n + 1]
            if nt:
                # torn inputs: linear prediction at most (a quadratic one amplifies the loop gain 7x, not 3x)
                pred = th1 if order == 0 else [2.0 * a - b for a, b in zip(th1, th2)]
                buf[tear0:tear0 + nt] = pred
            self._evaluate(ops)
            if nt:
                th2 = th1
                th1 = [item(x) for x in tear_one] if tear_one else \
                    [sum([item(x) for x in srcs]) for srcs in tear_srcs]
                res = max([abs(a - b) for a, b in zip(th1, pred)])
                buf[self.slot_residual] = res
                if res > max_res:
                    max_res = res
            self._point_done(n, t, log_idx, progress)
        return self._finish(stats, wall0, n_steps, h, max_res)

    def _point_done(self, n: int, t: float, log_idx, progress) -> None:
        """After the evaluation at a new point: the finite check, the log, progress."""
        buf = self.buf
        # NaN or Inf anywhere makes the sum of squares non-finite; a run-away beyond 1e100 makes it huge
        if not buf.dot(buf) < 1e200:
            self._check_finite(t)
        if (n + 1) % self.orch.decimation == 0:
            self._log_point(t, log_idx)
        if progress is not None and n % 1000 == 0:
            progress(t)

    def _log_point(self, t: float, log_idx) -> None:
        if self.logger is not None:
            self.logger.write(t, self.buf[:self.n_signals + 2] if log_idx is None else self.buf[log_idx])

    @staticmethod
    def _finish(stats: RunStats, wall0: float, n_steps: int, h: float, max_res: float) -> RunStats:
        stats.wall_time = _time.perf_counter() - wall0
        stats.steps = n_steps
        stats.sim_time = n_steps * h
        stats.max_loop_residual = max_res
        return stats

    def _grid(self):
        """(t0, h, number of steps, external inputs at the points, at each step's use point)."""
        orch = self.orch
        t0, t1, h = orch.start_time, orch.stop_time, orch.step_size
        n_steps = int(math.floor((t1 - t0) / h + 1e-9))
        if n_steps < 1:
            raise CosimError(f"{orch.path}: step_size {h} s is longer than the run {t0}–{t1} s")
        tr_at = tr_step = None
        if len(self.track_pos):
            grid = t0 + h * np.arange(n_steps + 1)
            tr_at = self.track.values(grid)
            mid = self.theta[self.track_pos] < 1.0
            tr_step = np.where(mid, self.track.values(grid[:-1] + 0.5 * h), tr_at[1:])
        return t0, h, n_steps, tr_at, tr_step

    def _start_point(self, track_values) -> int:
        """Consistent state at the start time: undriven inputs set once, track values, algebraic
        loops solved (Newton); returns the Newton iterations (0 without loops)."""
        buf = self.buf
        for i in self.names:
            a, b, c, d = self.region[i]
            if d > c:
                fmu = self.inst[i]
                comp, f_set, _, _ = fmu.raw()
                sb = fmu.bind(self.log_names[i][c - a:], buf, c)
                f_set(comp, sb[0], sb[1], sb[2])
        if track_values is not None:
            buf[self.slot_track0:self.slot_track0 + len(track_values)] = track_values
        iterations = 0
        if self.schedule.torn and self.orch.solve_initial_loops:
            iterations = self._solve_initial_loops()
        else:
            self._evaluate(self.ops_init)
        return iterations

    # -- logging and checks ------------------------------------------------------------
    def _log_index(self):
        """Buffer indices of the logged signals, or None when everything is logged."""
        names = self.logged_names()
        if len(names) == self.n_signals + 2:
            return None
        return np.array([self.slot[n] for n in names[:-2]] + [self.slot_residual, self.slot_iterations], dtype=int)

    def logged_names(self) -> list[str]:
        out = [f"{i}.{n}" for i in self.names for n in self.log_names[i] if self.orch.logged(f"{i}.{n}")]
        return out + ["master.loop_residual", "master.iterations"]

    def log_groups(self) -> dict[str, list[str]]:
        groups: dict[str, list[str]] = {}
        for full in self.logged_names():
            i, n = full.split(".", 1)
            groups.setdefault(i, []).append(n)
        return groups

    def _check_finite(self, t: float) -> None:
        buf = self.buf
        x = buf[: self.n_signals]
        bad = ~np.isfinite(x) | (np.abs(x) > DIVERGED)
        if not bad.any():
            return
        first = None  # the first non-finite signal in evaluation order is where it started
        for op in self.schedule.ops:
            for n in op.get_outputs + op.set_inputs:
                k = self.slot[f"{op.instance}.{n}"]
                if bad[k]:
                    first = (f"{op.instance}.{n}", buf[k])
                    break
            if first:
                break
        if first is None:
            k = int(np.argmax(bad))
            first = (next(n for n, s in self.slot.items() if s == k), buf[k])
        if self.logger is not None:
            log_idx = self._log_index()
            self.logger.write(t, buf[: self.n_signals + 2] if log_idx is None else buf[log_idx])
        what = "non-finite" if not np.isfinite(first[1]) else f"diverging (|value| > {DIVERGED:g})"
        raise SimulationStopped(f"signal {first[0]} became {first[1]:.6g} at t = {t:.6g} s (the first {what} "
                                f"signal); the run stopped and the log holds everything up to that point")
