"""The coupling error of one explicit step, for step control: what the FMUs were given over the step
against what the system's outputs say the inputs were.

Each input the step predicted (extrapolated from earlier points) is compared with its value from
the new point: at the step's end (kinematics, θ = 1) with the value there; at mid-step (forces,
θ = ½) with the quadratic through t_{n-1}, t_n, t_{n+1} at the middle.  Inputs given exactly
(track and sources, Gauss-Seidel's fresh states, held discrete signals) have no error.

Errors are weighed as forces, so units do not mix: an element's kinematic input by the
element's own impedance at that terminal (K·e_x, C·e_v, B·e_a from its ``<t>.<ax>.K/.C/.B``
outputs), a body's force input as it is (with impedance coupling, the error of G = F_ref +
K·x + C·v, the part of the force the body does not integrate itself).  Each is measured
against the largest force its terminal has carried, floored at 1e-3 of the largest force of
the system; an input without an impedance (another tool's element) against its own largest
magnitude, floored likewise within its kind.  ε = max over inputs of |e|/(tol · scale): ε ≤ 1
meets the tolerance, and the input with the largest ratio is named.
"""
from __future__ import annotations

import numpy as np

COEF = {"x": "K", "v": "C", "a": "B"}  # the element's impedance that turns a kinematic error into a force
FLOOR = 1e-3  # of the largest scale of the same kind
TINY = 1e-12


def mid_weights(h0: float, h: float) -> tuple[float, float, float]:
    """Weights on u_{n-1}, u_n, u_{n+1} (points −h0, 0, h) of the quadratic at h/2."""
    return -h * h / (4.0 * h0 * (h0 + h)), (0.5 * h + h0) / (2.0 * h0), (0.5 * h + h0) / (2.0 * (h + h0))


class CouplingError:
    """The scaled error ε of each step; ``exact``: the step inputs given exactly (no error)."""

    def __init__(self, system, imp, exact: np.ndarray, tolerance: float):
        plan, table = system.plan, system.table
        self.buf, self.tol, self.imp = system.buf, tolerance, imp
        name_of = {s: n for n, s in table.slot.items()}
        names = [name_of[int(s)] for s in system.in_slots]
        theta = system.theta
        est = [k for k in range(len(names)) if theta[k] > 0.0 and not exact[k]]
        self.pos = np.array(est, dtype=int)
        self.mid = theta[self.pos] < 1.0
        self.names = [names[k] for k in est]
        coef, scale, kind = [], [], []
        for k in est:
            base, last = names[k].rsplit(".", 1)
            c = f"{base}.{COEF.get(last, '?')}"
            f = next((f"{base}.{q}" for q in ("F", "M") if f"{base}.{q}" in table.slot), None)
            if last in COEF and c in table.slot and f is not None:  # (read: the plan reads what it needs)
                coef.append(table.slot[c])
                scale.append(table.slot[f])
                kind.append("F" if f.endswith(".F") else "M")
            else:
                coef.append(-1)
                scale.append(int(system.in_slots[k]))
                kind.append(last)
        self.coef = np.array(coef, dtype=int)
        self.has_coef = self.coef >= 0
        self.scale_slots = np.array(scale, dtype=int)
        kinds = sorted(set(kind))
        self.kind = np.array([kinds.index(q) for q in kind], dtype=int)
        self.n_kinds = len(kinds)
        self.p_slots = system.in_slots[self.pos]
        self.smax = np.full(len(est), TINY)
        self._impedance(plan, imp)
        self.update_scale()

    def _impedance(self, plan, imp) -> None:
        """Impedance-coupled force inputs: their G terms, by row of the estimated inputs."""
        self.g = None
        if imp is None:
            return
        at = {int(p): j for j, p in enumerate(self.pos)}
        rows = np.array([at.get(int(imp.p.force_pos[r]), -1) for r in imp.p.g_row], dtype=int)
        keep = rows >= 0
        self.g = (rows[keep], imp.p.g_coef[keep], np.flatnonzero(keep))

    def update_scale(self) -> None:
        """After an accepted point: the largest magnitude of every scale signal so far, floored at FLOOR
        of the largest of its kind; the next steps' errors are measured against tol times it."""
        np.maximum(self.smax, np.abs(self.buf[self.scale_slots]), out=self.smax)
        kmax = np.zeros(self.n_kinds)
        np.maximum.at(kmax, self.kind, self.smax)
        self.allowed = self.tol * np.maximum(self.smax, FLOOR * kmax[self.kind])

    def error(self, pred: np.ndarray, u0: np.ndarray, u_prev: np.ndarray | None, h0: float, h: float,
              motion: tuple | None) -> tuple[float, int]:
        """ε of the step t_n → t_n + h and the row of its worst input (NaN: a non-finite value).
        ``pred``: the inputs the step was given; ``u0``, ``u_prev``: every input at t_n and t_{n-1}
        (None: no usable earlier point), ``h0`` = t_n − t_{n-1} [s]; ``motion``: the impedance ring's
        motions (m_{n-1}, m_n), or None."""
        if not len(self.pos):
            return 0.0, -1
        pos = self.pos
        pred, u0 = pred[pos], u0[pos]
        u_prev = None if u_prev is None else u_prev[pos]
        buf = self.buf
        u1 = buf[self.p_slots]
        if u_prev is None:
            l_m, l_0, l_1 = 0.0, 0.5, 0.5
        else:
            l_m, l_0, l_1 = mid_weights(h0, h)
        ref = np.where(self.mid, l_0 * u0 + l_1 * u1 + (l_m * u_prev if u_prev is not None else 0.0), u1)
        e = pred - ref
        if self.g is not None and motion is not None and len(self.g[0]):
            rows, coef, cols = self.g
            m_prev, m_n = motion
            m1 = buf[self.imp.p.g_motion[cols]]
            m_n, m_prev = m_n[cols], m_prev[cols]
            m_mid = l_0 * m_n + l_1 * m1 + l_m * m_prev if u_prev is not None else 0.5 * (m_n + m1)
            e = e - np.bincount(rows, buf[coef] * (m_mid - m_n), minlength=len(e))
        e = np.where(self.has_coef, e * buf[np.maximum(self.coef, 0)], e)
        r = np.abs(e) / self.allowed
        worst = int(np.argmax(r))
        return float(r[worst]), worst
