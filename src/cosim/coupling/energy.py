"""Coupling energy monitor: the energy each force connection's coupling creates or destroys.

For a force F that an element exerts on a body's port (input ``i.p.ax.F`` with the
port's motion ``i.p.ax.x``, ``.v``), over each step

* the element did the work W_e = ½(F_n + F_{n+1})·Δx, with its actual force F at the
  two communication points (trapezoid);
* the body was given, and integrated, the force F_used: the step's input, held, less
  the impedance correction K·(x̄ − x_n) + C·(v̄ − v_n) + B·ā where the body integrates
  its own coupling (x̄, v̄ the means over the step, ā = Δv/h).

E = Σ (F_used − ½(F_n + F_{n+1}))·Δx [J] is the energy the coupling itself put into
the body (negative: took out).  Each connection's E is logged as
``master.coupling_energy.<i>.<p>.<ax>``.  The judgement is per element, over all the
connections its forces drive: what the coupling moves from one terminal to the other
(a stiff damper locking two bodies) cancels there, what it creates does not.  A stable,
converged coupling keeps an element's net E a small fraction of the energy that
crossed its connections (Σ|W_e|); an explicit coupling going unstable creates energy
step after step, and the monitor names the element while the values are still finite
(checked every 10 steps: above the threshold, and more than doubled at each of the last
three checks, which a start-up transient's one burst of coupling error is not).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

PREFIX = "master.coupling_energy."


class CouplingEnergyWarning(UserWarning):
    """A connection's coupling is creating (or destroying) more energy than the threshold allows."""


def warn(element: str, t: float, ratio: float, threshold: float) -> None:
    """The default reaction to an element whose coupling starts creating energy: a warning."""
    warnings.warn(f"the coupling of {element} is creating energy: {100 * ratio:.3g} % of the energy that "
                  f"crossed it by t = {t:.6g} s, and growing (threshold {100 * threshold:g} %); "
                  f"a smaller step_size or the implicit master will help", CouplingEnergyWarning, stacklevel=2)


@dataclass
class EnergySpec:
    """The monitored connections by name: (force input, its sources, the port's x and v outputs)."""

    targets: list[str] = field(default_factory=list)
    sources: list[list[str]] = field(default_factory=list)
    x: list[str] = field(default_factory=list)
    v: list[str] = field(default_factory=list)

    @property
    def elements(self) -> list[str]:
        """The element each connection belongs to (its first source's instance)."""
        return [s[0].split(".", 1)[0] for s in self.sources]

    @property
    def names(self) -> list[str]:
        return [PREFIX + t[:-2] for t in self.targets]


def spec(orch, connections) -> EnergySpec:
    """Every connection into a body's force input ``i.p.ax.F`` whose port outputs ``.x`` and ``.v``."""
    sp = EnergySpec()
    for c in connections:
        i, var = c.target.split(".", 1)
        if not var.endswith(".F") or var.count(".") < 2:
            continue
        pa, vars_ = var[:-2], orch.fmus[i].variables
        if vars_.get(f"{pa}.x") is None or vars_.get(f"{pa}.v") is None or \
                vars_[f"{pa}.x"].causality != "output" or vars_[f"{pa}.v"].causality != "output":
            continue
        sp.targets.append(c.target)
        sp.sources.append(list(c.sources))
        sp.x.append(f"{i}.{pa}.x")
        sp.v.append(f"{i}.{pa}.v")
    return sp


class EnergyMonitor:
    """The runtime side: bound to the master's buffer and step inputs.  As an observer of the
    execution it integrates at every point and judges every 10 steps; the explicit loop calls
    :meth:`before_step` once its inputs for the step are set."""

    def __init__(self, sp: EnergySpec, slot: dict, in_pos: dict, buf, xin, impedance, first: int,
                 threshold: float, on_warning=None):
        self.buf, self.xin, self.names = buf, xin, sp.names
        m = len(sp.targets)
        self.m, self.first, self.threshold = m, first, threshold
        self.x = np.array([slot[n] for n in sp.x], int)
        self.v = np.array([slot[n] for n in sp.v], int)
        self.src0 = np.array([slot[s[0]] for s in sp.sources], int)
        extra = [(k, slot[s]) for k, srcs in enumerate(sp.sources) for s in srcs[1:]]
        self.extra_k = np.array([k for k, _ in extra], int)
        self.extra_s = np.array([s for _, s in extra], int)
        self.pos = np.array([in_pos.get(t, -1) for t in sp.targets], int)
        self.given = self.pos >= 0  # a force input the step sets (else the body keeps its point value)
        self.f_slot = np.array([slot[t] for t in sp.targets], int)
        self._impedance(sp, slot, impedance)
        self.E = np.zeros(m)  # coupling energy [J]
        self.crossed = np.zeros(m)  # energy that crossed [J]
        self.warned: dict[str, tuple[float, float]] = {}
        self.flagged: list[tuple[str, float, float]] = []
        self._told = 0  # elements flagged when a run by tolerance last asked
        self.on_warning = on_warning if on_warning is not None else \
            (lambda element, t, ratio: warn(element, t, ratio, threshold))
        self.element_names = sorted(set(sp.elements))
        of = {e: k for k, e in enumerate(self.element_names)}
        self.element = np.array([of[e] for e in sp.elements], int)
        self.connections = {e: [n[len(PREFIX):] for n, x in zip(sp.names, sp.elements) if x == e]
                            for e in self.element_names}
        self.last = np.zeros(len(self.element_names))
        self.doublings = np.zeros(len(self.element_names), int)

    def _impedance(self, sp, slot, imp) -> None:
        """Where a connection is impedance-coupled: its G terms and its body's inertance input."""
        self.terms = None
        if not imp:
            return
        row_of = {int(s): k for k, s in enumerate(imp.force_slots)}
        mon = {int(slot[t]): k for k, t in enumerate(sp.targets)}
        keep = [j for j, r in enumerate(imp.g_row) if int(imp.force_slots[r]) in mon]
        self.terms = (np.array([mon[int(imp.force_slots[imp.g_row[j]])] for j in keep], int),
                      imp.g_coef[keep], imp.g_motion[keep])
        b_slot = []
        for t in sp.targets:
            b = f"{t[:-2]}.B"
            b_slot.append(slot[b] if b in slot and int(slot[t]) in row_of else -1)
        self.b_slot = np.array(b_slot, int)
        self.has_b = self.b_slot >= 0

    def start(self, h: float) -> None:
        """Index arrays for one gather before a step and one after it (h: the step [s])."""
        m, self.h = self.m, h
        rows, coef, motion, fac = [], [], [], []
        n_kc = 0
        if self.terms is not None:  # K·Δx and C·Δv at mid-step, B·Δv/h
            rows += list(self.terms[0])
            coef += list(self.terms[1])
            motion += list(self.terms[2])
            fac += [0.5] * len(self.terms[0])
            n_kc = len(fac)
            for k in np.flatnonzero(self.has_b):
                rows.append(k)
                coef.append(self.b_slot[k])
                motion.append(self.v[k])
                fac.append(1.0 / h)
        self.R = np.zeros((m, len(rows)))
        self.R[rows, np.arange(len(rows))] = 1.0
        self.fac = np.array(fac)
        self.b_terms = slice(n_kc, len(fac))  # the B·Δv/h terms: the only ones a step's length changes
        self.nt = len(rows)
        self.idx0 = np.concatenate([self.x, np.array(coef, int), np.array(motion, int)]).astype(int)
        self.idx1 = np.concatenate([self.x, self.src0, np.array(motion, int)]).astype(int)
        self.all_given = bool(self.given.all())
        self.f_prev = self._forces(self.buf[self.idx1])

    def _forces(self, now: np.ndarray) -> np.ndarray:
        f = now[self.m:2 * self.m]
        if len(self.extra_k):
            f = f.copy()
            np.add.at(f, self.extra_k, self.buf[self.extra_s])
        return f

    def before_step(self, h: float) -> None:
        """The state at t_n and the inputs the step was given (h: its length [s])."""
        if h != self.h:  # a step of another length (a last short step, a step controller)
            self.fac[self.b_terms] = 1.0 / h
            self.h = h
        m, nt = self.m, self.nt
        s0 = self.buf[self.idx0]
        self.x0, self.motion0 = s0[:m], s0[m + nt:]
        self.w = self.fac * s0[m:m + nt]
        if self.all_given:
            self.used = self.xin[self.pos]
        else:
            used = self.buf[self.f_slot]  # what the body holds from the evaluation
            used[self.given] = self.xin[self.pos[self.given]]
            self.used = used

    # -- as an observer of the execution (cosim.execution.observers) ----------------------------
    writes_signals = True  # master.coupling_energy.*: computed before the point is checked and logged

    def started(self, execution) -> None:
        self.start(execution.grid.h)

    def point(self, n: int, t: float, h: float) -> None:
        """After the evaluation at the point t that ends step n − 1 of length h."""
        self.after_point(h)
        if n % 10 == 0:
            self.check(t)

    def wants_smaller_step(self) -> bool:
        """Once after each element it newly flagged: a run by tolerance then takes smaller steps."""
        new = len(self.flagged) > self._told
        self._told = len(self.flagged)
        return new

    def finished(self, stats) -> None:
        stats.energy, stats.energy_warnings = self.summary(), self.flagged

    def after_point(self, h: float) -> None:
        m = self.m
        now = self.buf[self.idx1]
        dx = now[:m] - self.x0
        f = self._forces(now)
        f_el = 0.5 * (self.f_prev + f)
        used = self.used
        if self.nt:
            used = used - self.R @ (self.w * (now[2 * m:] - self.motion0))
        self.E += (used - f_el) * dx
        self.crossed += np.abs(f_el * dx)
        self.f_prev = f
        self.buf[self.first:self.first + m] = self.E

    def _per_element(self) -> tuple[np.ndarray, np.ndarray]:
        n = len(self.element_names)
        return (np.bincount(self.element, self.E, minlength=n), np.bincount(self.element, self.crossed, minlength=n))

    def check(self, t: float) -> list[tuple[str, float, float]]:
        """Elements whose net coupling energy first exceeds the threshold fraction of what crossed their
        connections and is growing fast: [(element, t, ratio)], each named once."""
        E, crossed = self._per_element()
        # measured against what crossed it, and at least 1 % of the most any element carried: an element
        # that has carried next to nothing yet is not judged on noise
        ratio = np.abs(E) / (crossed + 0.01 * max(float(crossed.max()), 1e-300))
        self.doublings = np.where(np.abs(E) > 2.0 * np.abs(self.last), self.doublings + 1, 0)
        self.last = E
        new = []
        for k in np.flatnonzero((ratio > self.threshold) & (self.doublings >= 3)):
            name = self.element_names[k]
            if name not in self.warned:
                self.warned[name] = (t, float(ratio[k]))
                new.append((name, t, float(ratio[k])))
        self.flagged += new
        for name, tt, r in new:
            if self.on_warning is not None:
                self.on_warning(f"{name} ({', '.join(self.connections[name])})", tt, r)
        return new

    def summary(self) -> list[dict]:
        """Per element: net coupling energy [J], energy crossed [J], their ratio and its connections'
        energies; largest ratio first."""
        E, crossed = self._per_element()
        per = {n: e for n, e in zip(self.names, self.E)}
        out = [{"element": name, "energy": float(e), "crossed": float(c), "ratio": float(abs(e) / c) if c > 0 else 0.0,
                "connections": {x: float(per[PREFIX + x]) for x in self.connections[name]}}
               for name, e, c in zip(self.element_names, E, crossed)]
        return sorted(out, key=lambda r: -r["ratio"])
