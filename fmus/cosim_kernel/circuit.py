"""The electrical side of a mechatronic strut: machine loop R_a + L_a + Z_e(s).

A ball-screw drives a permanent-magnet machine whose back-EMF e = K·v (v: relative
velocity [m/s]) drives the current i through R_a, L_a and the external circuit
Z_e; the machine pushes back with F = K·i.  K = sqrt(K_m): the 002 paper's
K_m = 70560 is the product of the EMF and force constants, so that the strut
admittance is b_m·s + c_m + K_m / (R_a + s·L_a + Z_e(s)) (its eq. 1).

Z_e is either

* a netlist: R…, L…, C… elements joined by ``+`` (series) and ``||`` (parallel),
  e.g. ``(C + (R2 || R3)) || (L + R1)``, with named values.  The circuit is set
  up by modified nodal analysis and reduced to an ODE whose states map to the
  physical inductor currents and capacitor voltages, so energy stored and
  dissipated are known element by element; or
* a rational impedance N(s)/D(s) (coefficients, highest power first, as printed
  in the paper's Tables 4-5), realised in state space; then only the machine
  current is a physical state and Z_e's own storage is not known.

States are integrated exactly for e linear over the step (matrix exponential),
so poles from 1 to 1e8 rad/s cost nothing and never go unstable.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import network as net


LEAK_OHM = 1e9  # parallel to each inductor (see from_netlist)


class CircuitError(ValueError):
    """A circuit that cannot be built."""


@dataclass
class Circuit:
    """x' = A x + B e;  i = C x + D e;  physical quantity q = Q[q] @ [x, e]."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: float
    quantities: dict = field(default_factory=dict)  # name -> row over [x..., e]
    dissipation: np.ndarray | None = None  # power = [x,e]ᵀ P [x,e]   (None: not known)
    storage: np.ndarray | None = None  # energy = [x,e]ᵀ S [x,e]     (None: not known)

    @property
    def n(self) -> int:
        return self.A.shape[0]

    def current(self, x, e) -> float:
        return float(self.C @ x + self.D * e)

    def quantity(self, name, x, e) -> float:
        return float(self.quantities[name] @ np.append(x, e))

    def power_dissipated(self, x, e):
        if self.dissipation is None:
            return None
        w = np.append(x, e)
        return float(w @ self.dissipation @ w)

    def energy_stored(self, x, e):
        if self.storage is None:
            return None
        w = np.append(x, e)
        return float(w @ self.storage @ w)

    def admittance(self, omega) -> np.ndarray:
        """i/e of the whole loop at ω [rad/s]."""
        s = 1j * np.atleast_1d(np.asarray(omega, float))
        out = np.empty(len(s), complex)
        for k, sk in enumerate(s):
            out[k] = (self.C @ np.linalg.solve(sk * np.eye(self.n) - self.A, self.B)) + self.D \
                if self.n else self.D
        return out

    def admittance_tf(self) -> tuple[np.ndarray, np.ndarray]:
        """i/e of the whole loop as (numerator, denominator) polynomials in s."""
        if not self.n:
            return np.array([float(self.D)]), np.array([1.0])
        from scipy.signal import ss2tf  # here, not at import (scipy costs an FMU time to load)

        num, den = ss2tf(self.A, self.B.reshape(-1, 1), self.C.reshape(1, -1), np.array([[float(self.D)]]))
        return np.trim_zeros(num[0], "f") if np.any(num[0]) else np.zeros(1), den

    def state_for(self, known: dict, e: float) -> np.ndarray:
        """The state after switching to this circuit: each inductor current and capacitor
        voltage takes its value from ``known`` (by element name; ``i`` the machine current),
        elements new to the circuit start empty (no current, uncharged); least squares with
        minimum norm where the states are not all physical (transfer functions)."""
        rows, rhs = [], []
        for name, q in self.quantities.items():
            if name == "v_terminal":
                continue
            rows.append(q[:-1])
            rhs.append(known.get(name, 0.0) - q[-1] * e)
        if not rows or self.n == 0:
            return np.zeros(self.n)
        return np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)[0]

    def known_quantities(self, x, e) -> dict:
        return {n: self.quantity(n, x, e) for n in self.quantities}


def _place(tree, a, b, branches, counter):
    """Assign the elements of a series/parallel tree to branches between nodes a and b."""
    if isinstance(tree, net.Element):
        branches.append((tree.name, a, b))
        return
    if tree.op == "parallel":
        for p in tree.parts:
            _place(p, a, b, branches, counter)
        return
    nodes = [a] + [counter.__next__() for _ in tree.parts[:-1]] + [b]
    for p, n1, n2 in zip(tree.parts, nodes[:-1], nodes[1:]):
        _place(p, n1, n2, branches, counter)


def from_netlist(expr: str, values: dict, Ra: float, La: float) -> Circuit:
    """The machine loop R_a + L_a + (netlist) as a state-space circuit with physical states."""
    if not La > 0.0:
        raise CircuitError("the machine inductance L_a must be > 0 H")
    tree = net.parse(expr, letters="RLC", layouts={})
    names = net.elements(tree)
    missing = [n for n in names if n not in values]
    if missing:
        raise CircuitError(f"circuit {net._q(expr)}: no value for {', '.join(missing)}")
    counter = iter(range(4, 10_000))
    branches = [("__Ra", 1, 2), ("__La", 2, 3)]
    _place(tree, 3, 0, branches, counter)
    # every inductor gets a 1 GΩ resistor in parallel: inductors in series (a cut-set of
    # inductors, e.g. L_a + L) then stay an index-1 system; the leak is below 1e-9 W per volt²
    for name, a, b in [br for br in branches if br[0].lstrip("_")[0] == "L"]:
        branches.append((f"__Rp_{name}", a, b))
    vals = dict(values, __Ra=Ra, __La=La, **{f"__Rp_{n}": LEAK_OHM for n, _, _ in branches
                                             if n.lstrip("_")[0] == "L"})
    nodes = sorted({n for _, a, b in branches for n in (a, b)} - {0})
    idx = {n: k for k, n in enumerate(nodes)}
    inductors = [br for br in branches if br[0].lstrip("_")[0] == "L"]
    nn, nl = len(nodes), len(inductors)
    nx = nn + nl + 1  # potentials, inductor currents, source current
    E = np.zeros((nx, nx))
    A = np.zeros((nx, nx))
    B = np.zeros(nx)

    def col(n):
        return idx.get(n)

    # KCL rows (one per node): currents leaving the node
    for name, a, b in branches:
        kind, v = name.lstrip("_")[0], float(vals[name])
        ia, ib = col(a), col(b)
        if kind == "R":
            if name == "__Ra" and v == 0.0:
                v = 1e-12  # a vanishing armature resistance: short circuit
            g = 1.0 / v
            for p, sgn in ((ia, 1.0), (ib, -1.0)):
                if p is not None:
                    if ia is not None:
                        A[p, ia] -= sgn * g
                    if ib is not None:
                        A[p, ib] += sgn * g
        elif kind == "C":
            for p, sgn in ((ia, 1.0), (ib, -1.0)):
                if p is not None:
                    if ia is not None:
                        E[p, ia] += sgn * v
                    if ib is not None:
                        E[p, ib] -= sgn * v
    for k, (name, a, b) in enumerate(inductors):
        ia, ib, il = col(a), col(b), nn + k
        if ia is not None:
            A[ia, il] -= 1.0
        if ib is not None:
            A[ib, il] += 1.0
        # L di/dt = φa - φb
        E[il, il] = float(vals[name])
        if ia is not None:
            A[il, ia] = 1.0
        if ib is not None:
            A[il, ib] = -1.0
    i_s = nx - 1
    A[idx[1], i_s] += 1.0  # the source injects i_s into node 1
    A[i_s, idx[1]] = 1.0  # φ1 = e  →  0 = φ1 - e
    B[i_s] = -1.0
    # node rows read: Σ C d(φa-φb)/dt = -Σ G (φa-φb) - Σ i_L + i_s (currents leaving on the left)
    return _reduce(E, A, B, i_s, branches, vals, idx, nn, inductors)


def _reduce(E, A, B, i_s, branches, vals, idx, nn, inductors) -> Circuit:
    nx = E.shape[0]
    U, sig, Vt = np.linalg.svd(E)
    r = int(np.sum(sig > 1e-12 * max(sig.max(), 1e-300)))
    V = Vt.T
    At = U.T @ A @ V
    Bt = U.T @ B
    A11, A12, A21, A22 = At[:r, :r], At[:r, r:], At[r:, :r], At[r:, r:]
    B1, B2 = Bt[:r], Bt[r:]
    try:
        K21 = np.linalg.solve(A22, A21)
        K2b = np.linalg.solve(A22, B2)
    except np.linalg.LinAlgError:
        raise CircuitError("circuit has a loop of capacitors with the source or a cut-set of inductors "
                           "(not index 1)") from None
    S1 = np.diag(1.0 / sig[:r])
    Ar = S1 @ (A11 - A12 @ K21)
    Br = S1 @ (B1 - A12 @ K2b)
    # x = M z + N e
    M = V[:, :r] - V[:, r:] @ K21
    N = -V[:, r:] @ K2b

    def row_of(c):  # a linear combination c of x as a row over [z, e]
        return np.append(c @ M, c @ N)

    unit = np.eye(nx)
    i_row = row_of(unit[i_s])
    quantities = {"i": i_row, "v_terminal": row_of(unit[idx[3]])}
    P = np.zeros((r + 1, r + 1))
    S = np.zeros((r + 1, r + 1))
    for name, a, b in branches:
        kind, v = name.lstrip("_")[0], float(vals[name])
        dv = np.zeros(nx)
        if a in idx:
            dv[idx[a]] += 1.0
        if b in idx:
            dv[idx[b]] -= 1.0
        w = row_of(dv)
        if kind == "R":
            g = 1.0 / (v if v != 0.0 else 1e-12)
            P += g * np.outer(w, w)
        elif kind == "C":
            S += 0.5 * v * np.outer(w, w)
            quantities[f"v_{name}"] = w
    for k, (name, a, b) in enumerate(inductors):
        w = row_of(unit[nn + k])
        S += 0.5 * float(vals[name]) * np.outer(w, w)
        quantities["i" if name == "__La" else f"i_{name}"] = w
    return Circuit(Ar, Br.reshape(-1, 1)[:, 0], i_row[:-1], float(i_row[-1]), quantities, P, S)


MAX_ORDER = 20  # of a circuit given as a transfer function (its realisation's states)


def from_transfer_function(num, den, Ra: float, La: float) -> Circuit:
    """The machine loop R_a + s·L_a + N(s)/D(s): states (i, Z_e's realisation)."""
    if not La > 0.0:
        raise CircuitError("the machine inductance L_a must be > 0 H")
    num = np.trim_zeros(np.atleast_1d(np.asarray(num, float)), "f")
    den = np.trim_zeros(np.atleast_1d(np.asarray(den, float)), "f")
    if den.size == 0 or not np.any(den):
        raise CircuitError("Z_e denominator is zero")
    if num.size > den.size:
        raise CircuitError("Z_e = N/D must be proper (degree of N at most that of D)")
    if den.size - 1 > MAX_ORDER:
        raise CircuitError(f"Z_e of degree {den.size - 1}: a circuit's transfer function has at most degree "
                           f"{MAX_ORDER}")
    num, den = num / den[0], den / den[0]
    n = den.size - 1
    Dz = float(num[0]) if num.size == den.size else 0.0
    rem = np.polysub(np.pad(num, (den.size - num.size, 0)), Dz * den)[1:] if n else np.zeros(0)
    # controllable canonical realisation of the strictly proper rest: v = Cz x + Dz i, x' = Az x + Bz i
    Az = np.zeros((n, n))
    if n:
        Az[0, :] = -den[1:]
        Az[1:, :-1] = np.eye(n - 1)
    Bz = np.zeros(n)
    if n:
        Bz[0] = 1.0
    Cz = rem
    # states [i, x]:  L_a i' = e - (R_a + Dz) i - Cz x;  x' = Az x + Bz i
    A = np.zeros((n + 1, n + 1))
    A[0, 0] = -(Ra + Dz) / La
    A[0, 1:] = -Cz / La
    A[1:, 0] = Bz
    A[1:, 1:] = Az
    B = np.zeros(n + 1)
    B[0] = 1.0 / La
    C = np.zeros(n + 1)
    C[0] = 1.0
    q_i = np.zeros(n + 2)
    q_i[0] = 1.0
    q_v = np.zeros(n + 2)  # voltage across Z_e: Cz x + Dz i
    q_v[0], q_v[1:n + 1] = Dz, Cz
    P_store, M_diss = _passive_storage(Az, Bz, Cz, Dz)
    S = D = None
    if P_store is not None:  # energies over [i, x, e]: ½ L_a i² + xᵀPx, R_a i² + Z_e's dissipation
        S = np.zeros((n + 2, n + 2))
        S[0, 0] = 0.5 * La
        S[1:n + 1, 1:n + 1] = P_store
        D = np.zeros((n + 2, n + 2))
        D[0, 0] = Ra
        order = [*range(1, n + 1), 0]  # M_diss is over [x, i]
        for a, ia in enumerate(order):
            for b, ib in enumerate(order):
                D[ia, ib] += M_diss[a, b]
    return Circuit(A, B, C, 0.0, {"i": q_i, "v_terminal": q_v}, D, S)


def _passive_storage(A, B, C, D):
    """A storage function V = xᵀPx of the impedance v = Z(s) i (positive-real lemma).

    With D > 0, P solves Aᵀ P + P A + (P B − Cᵀ/2) D⁻¹ (Bᵀ P − C/2) = 0; then the
    dissipation rate v·i − dV/dt = [x, i]ᵀ M [x, i] with M ⪰ 0 — the energy Z_e stores and
    the energy it dissipates.  Returns (P, M), or (None, None) when no such P is found (the
    circuit's own storage is then unknown and its energy counts as dissipated)."""
    from scipy.linalg import solve_continuous_are

    n = A.shape[0]
    if n == 0 or not D > 0:
        return (np.zeros((0, 0)), np.array([[D]])) if n == 0 and D >= 0 else (None, None)
    Bm, Cm = B.reshape(n, 1), C.reshape(1, n)
    try:
        P = solve_continuous_are(A, Bm, np.zeros((n, n)), np.array([[-D]]), s=-Cm.T / 2)
    except (ValueError, np.linalg.LinAlgError):
        return None, None
    P = 0.5 * (P + P.T)
    M = np.block([[-(A.T @ P + P @ A), (Cm.T - 2 * P @ Bm) / 2], [(Cm - 2 * Bm.T @ P) / 2, np.array([[D]])]])
    scale = max(np.abs(M).max(), 1e-300)
    if np.linalg.eigvalsh(P).min() < -1e-9 * max(np.abs(P).max(), 1e-300) or \
            np.linalg.eigvalsh(M).min() < -1e-9 * scale:
        return None, None
    return P, M


class Integrator:
    """Exact first-order-hold steps of a circuit for e linear over each step."""

    def __init__(self, circuit: Circuit):
        self.c = circuit
        self.hold = net.FirstOrderHold(circuit.A, circuit.B.reshape(-1, 1)) if circuit.n else None

    def step(self, x, e0, e1, h):
        if self.hold is None:
            return x
        return self.hold.step(x, e0, e1, h)


def parse(text: str, Ra: float, La: float) -> Circuit:
    """A circuit from its text: ``EXPR; NAME=VALUE, …`` (netlist), ``tf: n… / d…``
    (Z_e = N/D, highest power first), ``open`` (Z_e = ∞) or ``short`` (Z_e = 0)."""
    t = text.strip()
    if t.lower() == "open":
        return Circuit(np.zeros((0, 0)), np.zeros(0), np.zeros(0), 0.0, {"i": np.zeros(1)},
                       np.zeros((1, 1)), np.zeros((1, 1)))
    if t.lower() == "short":
        return from_transfer_function([0.0], [1.0], Ra, La)
    if t.lower().startswith("tf:"):
        body = t[3:]
        if "/" not in body:
            raise CircuitError(f"circuit {net._q(text)}: expected 'tf: n... / d...'")
        num, den = body.split("/", 1)
        try:
            return from_transfer_function([float(x) for x in num.split()], [float(x) for x in den.split()], Ra, La)
        except ValueError as e:
            raise CircuitError(f"circuit {net._q(text)}: {e}") from None
    expr, _, vals = t.partition(";")
    values = {}
    for item in filter(None, (v.strip() for v in vals.split(","))):
        name, eq, value = item.partition("=")
        if not eq:
            raise CircuitError(f"circuit {net._q(text)}: expected NAME=VALUE, got {net._q(item)}")
        try:
            values[name.strip()] = float(value)
        except ValueError:
            raise CircuitError(f"circuit {net._q(text)}: {net._q(name.strip(), 24)} = {net._q(value.strip(), 24)} is not a number") from None
    try:
        return from_netlist(expr, values, Ra, La)
    except net.NetworkError as e:
        raise CircuitError(f"circuit {net._q(text)}: {e}") from None
