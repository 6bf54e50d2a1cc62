"""Impedance coupling: each body integrates its step with the impedance of its attachments.

An element reports, with each force, its local stiffness, damping and inertance K, C, B
at the terminal (``<t>.<ax>.K/.C/.B``, cross terms ``<t>.<ax>.K_<ax2>``); connections sum
them into the body's inputs of the same names.  For a body force input F (port p, axis
ax) whose impedance inputs are driven, the master

* at a communication point gives the body the force its elements exert with the body's
  own acceleration at zero, F_ref = Σ F_e + Σ B_e·a_e (a_e the acceleration element e was
  given), so the inerter's loop through the body's own acceleration is gone and the body
  finds its acceleration as (F_ref + …)/(m + B);
* for the step, extrapolates G = F_ref + K·x + C·v (x, v the port's motion at the point:
  the force with the body's own motion taken out) to mid-step and gives the body
  F = G̃ − K·x_n − C·v_n.  The body integrates (m + B)·a + C·v + K·x = F + K·x_n + C·v_n
  exactly, so its own coupling is implicit and only the rest (the other terminal, the
  element's slow states) is explicit.

For an inerter b between m1 and m2 the explicit loop gain drops from b(1/m1 + 1/m2) to
b²/((m1 + b)(m2 + b)) < 1.  A connection whose body or element has no impedance
variables (an FMU from another tool) is coupled as before.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

_KIND = re.compile(r"[KCB](_[A-Za-z0-9]+)?")


def is_impedance(variable: str) -> bool:
    """``p.ax.K``, ``p.ax.C_yaw`` …: a variable of the impedance port convention."""
    parts = variable.split(".")
    return len(parts) >= 3 and bool(_KIND.fullmatch(parts[-1]))


def body_force(orch, target: str) -> bool:
    """An impedance input ``i.p.ax.K…`` sits beside a force input ``i.p.ax.F`` (a body's port)."""
    i, var = target.split(".", 1)
    return is_impedance(var) and f"{var.rsplit('.', 1)[0]}.F" in orch.fmus[i].variables


@dataclass
class ImpedanceSpec:
    """What the impedance coupling reads and writes, by signal name."""

    force: list[str]  # body force inputs with impedance, "i.p.ax.F"
    products: list[tuple[str, str, str]]  # (force input, element's B output, element's a input): F_ref += B·a
    terms: list[tuple[int, str, str]]  # (row in force, body's K/C input, body's x/v output): KX += K·x
    extra_sources: dict[str, list[str]]  # force input -> element outputs it also reads (evaluation order)


@dataclass
class ImpedancePlan:
    """The spec with buffer slots and step-input positions."""

    force_slots: np.ndarray
    force_pos: np.ndarray
    prod_dst: np.ndarray
    prod_b: np.ndarray
    prod_a: np.ndarray
    g_row: np.ndarray
    g_coef: np.ndarray
    g_motion: np.ndarray

    def __bool__(self) -> bool:
        return bool(len(self.force_slots))


def spec(orch, driven: set[str]) -> ImpedanceSpec:
    """The impedance couplings of ``orch``: every body force input whose impedance inputs a
    connection drives (``driven``: the inputs connections drive)."""
    force, prods, terms, extra = [], [], [], {}
    for c in orch.connections:
        i, var = c.target.split(".", 1)
        if not var.endswith(".F") or var.count(".") < 2:
            continue
        pa = var[:-2]  # "p.ax"
        imp_in = [n for n in orch.fmus[i].variables if n.startswith(pa + ".") and is_impedance(n)
                  and f"{i}.{n}" in driven]
        if not imp_in:
            continue
        row = len(force)
        force.append(c.target)
        port = pa.rsplit(".", 1)[0]
        for n in imp_in:
            kind = n.rsplit(".", 1)[1]
            axis2 = kind.split("_", 1)[1] if "_" in kind else pa.rsplit(".", 1)[1]
            if kind[0] in "KC":
                terms.append((row, f"{i}.{n}", f"{i}.{port}.{axis2}.{'x' if kind[0] == 'K' else 'v'}"))
        if f"{i}.{pa}.B" not in driven:
            continue
        for s in c.sources:
            e, out = s.split(".", 1)
            ta, evars = out[:-2], orch.fmus[e].variables
            if out.endswith(".F") and f"{ta}.B" in evars and f"{ta}.a" in evars:
                prods.append((c.target, f"{e}.{ta}.B", f"{e}.{ta}.a"))
                extra.setdefault(c.target, []).append(f"{e}.{ta}.B")
    return ImpedanceSpec(force, prods, terms, extra)


def bind_slots(sp: ImpedanceSpec, slot: dict[str, int], in_pos: dict[str, int]) -> ImpedancePlan:
    """The spec with names turned into buffer slots and step-input positions."""
    def s(names) -> np.ndarray:
        return np.array([slot[n] for n in names], dtype=int)

    return ImpedancePlan(s(sp.force), np.array([in_pos[f] for f in sp.force], dtype=int),
                         s([d for d, _, _ in sp.products]), s([b for _, b, _ in sp.products]),
                         s([a for _, _, a in sp.products]), np.array([r for r, _, _ in sp.terms], dtype=int),
                         s([k for _, k, _ in sp.terms]), s([x for _, _, x in sp.terms]))


class ImpedanceCoupling:
    """The runtime side.  The step's force input is G extrapolated to mid-step less K·x_n + C·v_n,
    G = F_ref + K·x + C·v with the coefficients of the point t_n (a contact that opens or closes
    changes K: the history must not jump with it).  The input predictor already gives the
    extrapolated F_ref (the force inputs hold F_ref at the points), so the step adds
    K_n·(ext(x) − x_n) + C_n·(ext(v) − v_n), the motions kept in a ring of their last three values."""

    def __init__(self, p: ImpedancePlan, buf: np.ndarray, xin: np.ndarray, weights: np.ndarray):
        self.p, self.buf, self.xin = p, buf, xin
        self.m, nt = len(p.force_slots), len(p.g_coef)
        self.hist = np.zeros((3, nt))
        self.flat = self.hist.reshape(-1)
        self.nt = nt
        self.reweight(weights)

    def reweight(self, weights: np.ndarray) -> None:
        """The extrapolation weights (3,) of the motions to the step's use point."""
        w = np.array([weights[0] - 1.0, weights[1], weights[2]])
        # rotated so that row r of the ring holds the motions at t_n when n % 3 == r
        self.rot = [np.concatenate([np.full(self.nt, w[(r - j) % 3]) for j in range(3)]) for r in range(3)]

    def start(self) -> None:
        """At the start time: every history row holds the motions at t_0."""
        self.hist[:] = self.buf[self.p.g_motion]

    def record(self, n: int) -> None:
        """After the evaluation at point n."""
        self.hist[n % 3] = self.buf[self.p.g_motion]

    def step_inputs_weighted(self, r: int, w: np.ndarray) -> None:
        """As :meth:`step_inputs`, with the motions at t_n in ring row ``r`` and the weights ``w`` (3,)
        on t_n, t_{n-1}, t_{n-2} (an uneven history: a step controller's)."""
        hist = self.hist
        dm = (w[0] - 1.0) * hist[r] + w[1] * hist[(r - 1) % 3] + w[2] * hist[(r - 2) % 3]
        p = self.p
        self.xin[p.force_pos] += np.bincount(p.g_row, self.buf[p.g_coef] * dm, minlength=self.m)

    def step_inputs(self, n: int) -> None:
        """Add to the extrapolated force inputs of the step from point n the motion terms."""
        dm = (self.rot[n % 3] * self.flat).reshape(3, self.nt).sum(axis=0)  # ext(motion) − motion_n
        p = self.p
        self.xin[p.force_pos] += np.bincount(p.g_row, self.buf[p.g_coef] * dm, minlength=self.m)
