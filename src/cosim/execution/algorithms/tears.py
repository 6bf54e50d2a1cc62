"""Algebraic loops of the explicit loop: torn inputs predicted, and inertance loops solved where linear."""
from __future__ import annotations

import numpy as np


class Tears:
    """Torn inputs of algebraic loops: predicted linearly at most before each evaluation (a quadratic
    prediction amplifies the loop gain 7x, not 3x), and the mismatch afterwards.

    With ``solve`` (impedance coupling), the loop is then solved exactly where it is linear, without
    evaluating again: the sensitivity S of every signal to the torn inputs is measured once at the
    start (one evaluation per torn input), and after each evaluation the buffer moves by S·Δ with
    Δ = (I − J)⁻¹·(implied − predicted), J the loop's own rows of S.  Inertance loops are linear
    (forces b·a, accelerations F/(m + B)), so the accelerations and inerter forces at every point
    are those of the solved loop.  A loop found nonlinear at the start is only predicted."""

    def __init__(self, system, order: int, solve: bool = False):
        self.buf, self.order = system.buf, order
        self.tear0, self.nt = system.table.tear0, len(system.schedule.torn)
        self.slot_residual = system.table.residual
        srcs = system.plan.tear_src
        self.one = [s[0] for s in srcs] if all(len(s) == 1 for s in srcs) else None
        self.srcs = srcs
        self.th1 = [float(v) for v in self.buf[self.tear0:self.tear0 + self.nt]]  # solved at the start
        self.th2 = list(self.th1)
        self.pred = self.th1
        self.solver = LoopSolver.measure(system) if solve else None

    def _implied(self) -> list[float]:
        item = self.buf.item
        if self.one is not None:
            return [item(x) for x in self.one]
        return [sum([item(x) for x in s]) for s in self.srcs]

    def predict(self, ratio: float = 1.0) -> None:
        """Before the evaluation; ``ratio``: this step over the last (0: hold, after a discontinuity)."""
        if self.order == 0 or ratio == 0.0:
            self.pred = self.th1
        elif ratio == 1.0:
            self.pred = [2.0 * a - b for a, b in zip(self.th1, self.th2)]
        else:
            self.pred = [a + ratio * (a - b) for a, b in zip(self.th1, self.th2)]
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


class LoopSolver:
    """The linear correction of the torn inputs and of every signal that depends on them."""

    def __init__(self, buf, rows: np.ndarray, S: np.ndarray, inv: np.ndarray):
        self.buf, self.rows, self.S, self.inv = buf, rows, S, inv

    @classmethod
    def measure(cls, system) -> "LoopSolver | None":
        buf, n, t0 = system.buf, len(system.schedule.torn), system.table.tear0
        covered = system.covered_tears()
        if not covered.any():
            return None
        base = buf.copy()
        S = np.zeros((len(buf), n))
        eps = np.zeros(n)
        for k in np.flatnonzero(covered):  # one-sided differences: the loop is checked linear below
            eps[k] = 1e-4 * max(1.0, abs(base[t0 + k]))
            buf[:] = base
            buf[t0 + k] += eps[k]
            system.evaluate(system.ops_init)
            S[:, k] = (buf - base) / eps[k]
        # linear: a combined perturbation, twice as large, moves every signal as the columns predict
        buf[:] = base
        buf[t0:t0 + n] += 2.0 * eps
        system.evaluate(system.ops_init)
        moved, predicted = buf - base, S @ (2.0 * eps)
        buf[:] = base
        system.evaluate(system.ops_init)
        if not np.allclose(moved, predicted, rtol=1e-5, atol=1e-9 * max(1.0, float(np.abs(predicted).max()))):
            return None  # a nonlinear loop: predicted, not solved
        S[np.abs(S) < 1e-12 * max(1.0, float(np.abs(S).max()))] = 0.0
        J = np.array([S[s].sum(axis=0) for s in system.plan.tear_src])  # implied torn values over torn values
        try:
            inv = np.linalg.inv(np.eye(n) - J)
        except np.linalg.LinAlgError:
            return None
        rows = np.flatnonzero(np.any(S != 0.0, axis=1))
        return cls(buf, rows, S[rows], inv)

    def correct(self, residual: np.ndarray) -> None:
        self.buf[self.rows] += self.S @ (self.inv @ residual)
