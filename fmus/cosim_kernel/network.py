"""Two-terminal mechanical networks of springs, dampers and inerters.

A network is written as text: element names joined by ``+`` (series) and
``||`` (parallel), with parentheses; mixing both operators at one level needs
parentheses, so ``k || (c + b)`` is spring k in parallel with damper c in
series with inerter b.  An element's kind is the first letter of its name:
``k…`` spring [N/m], ``c…`` damper [N·s/m], ``b…`` inerter [kg].

Named layouts (the papers' names):

* ``S1``  spring || damper                    (002, 001 passive)
* ``S2``  spring || damper || inerter         (002, 001 parallel inerter)
* ``S3``  spring || (damper + inerter)        (002)
* ``series_inerter``  the same topology as S3: 004 paper Fig. 6, spring k2 in
  parallel with a damper c in series with an inerter b (its eqs. 4–6).

The network maps the strut extension delta [m] to the force F [N] it
transmits (tension positive) by the transfer function G(s) = s·Y(s), Y being
the velocity admittance.  G is split into a polynomial part
d0 + d1·s + d2·s² (stiffness, damping, inertance seen directly) and a strictly
proper rest realised as a state-space system driven by delta, integrated
exactly for delta a cubic over each step that matches the extension and its
rate at both ends (Hermite): a branch whose time constant is near the step
then sees a rate that does not jump at the communication points.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from . import impedance as imp

H_FIRST = 1e-3  # [s] the step assumed for the impedance before the first doStep tells the real one

LAYOUTS = {
    "S1": "k || c",
    "S2": "k || c || b",
    "S3": "k || (c + b)",
    "series_inerter": "k || (c + b)",
}

_TOKEN = re.compile(r"\s*(\|\||\+|\(|\)|[A-Za-z_][A-Za-z0-9_]*)")


class NetworkError(ValueError):
    """A network string that cannot be parsed or evaluated."""


@dataclass(frozen=True)
class Element:
    name: str

    @property
    def kind(self) -> str:
        return self.name[0]


@dataclass(frozen=True)
class Combination:
    op: str  # "series" or "parallel"
    parts: tuple


def expand_layout(text: str) -> str:
    """Return the network expression for a layout name, or the text itself."""
    return LAYOUTS.get(text.strip(), text)


MAX_TOKENS = 400  # symbols of a network expression (elements, operators, parentheses)


def _q(text: str, n: int = 40) -> str:
    """The network text quoted in an error, clipped to ``n`` characters."""
    r = repr(text)
    return r if len(r) <= n else r[: n - 1] + "…"


def parse(text: str, letters: str = "kcb", layouts: dict | None = None):
    """Parse a network expression into a tree of Element / Combination.

    ``letters``: the allowed first letters of element names (``kcb`` mechanical, ``RLC``
    electrical); ``layouts``: named expressions (default: the mechanical layouts)."""
    src = (LAYOUTS if layouts is None else layouts).get(text.strip(), text)
    tokens, pos = [], 0
    while pos < len(src):
        m = _TOKEN.match(src, pos)
        if not m:
            if src[pos:].strip() == "":
                break
            raise NetworkError(f"network {_q(text)}: unexpected {src[pos:].strip()[:10]!r} at column {pos + 1}")
        tokens.append(m.group(1))
        pos = m.end()
    if not tokens:
        raise NetworkError("network is empty; expected e.g. 'k || c || b'")
    if len(tokens) > MAX_TOKENS:
        raise NetworkError(f"network {_q(text)}: {len(tokens)} symbols; expected at most {MAX_TOKENS}")
    tree, i = _parse_expr(tokens, 0, text, letters)
    if i != len(tokens):
        raise NetworkError(f"network {_q(text)}: unexpected {tokens[i]!r}")
    return tree


def _parse_expr(tokens, i, text, letters):
    parts = []
    op = None
    node, i = _parse_atom(tokens, i, text, letters)
    parts.append(node)
    while i < len(tokens) and tokens[i] in ("+", "||"):
        this = "series" if tokens[i] == "+" else "parallel"
        if op is not None and this != op:
            raise NetworkError(f"network {_q(text)}: mixing '+' and '||' needs parentheses")
        op = this
        node, i = _parse_atom(tokens, i + 1, text, letters)
        parts.append(node)
    if op is None:
        return parts[0], i
    return Combination(op, tuple(parts)), i


def _parse_atom(tokens, i, text, letters):
    if i >= len(tokens):
        raise NetworkError(f"network {_q(text)}: ends where an element was expected")
    tok = tokens[i]
    if tok == "(":
        node, i = _parse_expr(tokens, i + 1, text, letters)
        if i >= len(tokens) or tokens[i] != ")":
            raise NetworkError(f"network {_q(text)}: missing ')'")
        return node, i + 1
    if tok[0] not in letters:
        kinds = {"k": "k (spring)", "c": "c (damper)", "b": "b (inerter)", "R": "R (resistor)",
                 "L": "L (inductor)", "C": "C (capacitor)"}
        names = ", ".join(kinds.get(x, x) for x in letters)
        raise NetworkError(f"network {_q(text)}: element {tok!r} must start with one of {names}")
    return Element(tok), i + 1


def elements(tree) -> list[str]:
    """Names of the elements in a parsed network, in order of appearance."""
    if isinstance(tree, Element):
        return [tree.name]
    out = []
    for p in tree.parts:
        for n in elements(p):
            if n not in out:
                out.append(n)
    return out


def _trim(p):
    p = np.atleast_1d(np.asarray(p, dtype=float))
    nz = np.flatnonzero(p != 0.0)
    return p[nz[0]:] if nz.size else np.zeros(1)


def admittance(tree, values: dict) -> tuple[np.ndarray, np.ndarray]:
    """Velocity admittance Y(s) = F/V as (numerator, denominator) polynomials."""
    if isinstance(tree, Element):
        v = float(values[tree.name])
        if tree.kind == "k":
            return np.array([v]), np.array([1.0, 0.0])  # k/s
        if tree.kind == "c":
            return np.array([v]), np.array([1.0])  # c
        return np.array([v, 0.0]), np.array([1.0])  # b s
    y = admittance(tree.parts[0], values)
    for part in tree.parts[1:]:
        y2 = admittance(part, values)
        y = parallel(y, y2) if tree.op == "parallel" else series(y, y2)
    return y


def parallel(y1, y2) -> tuple[np.ndarray, np.ndarray]:
    """Admittance of two admittances (num, den) in parallel: Y1 + Y2."""
    (n1, d1), (n2, d2) = y1, y2
    return _tidy(np.polyadd(np.polymul(n1, d2), np.polymul(n2, d1)), np.polymul(d1, d2))


def series(y1, y2) -> tuple[np.ndarray, np.ndarray]:
    """Admittance of two admittances (num, den) in series: Y1 Y2 / (Y1 + Y2)."""
    (n1, d1), (n2, d2) = y1, y2
    return _tidy(np.polymul(n1, n2), np.polyadd(np.polymul(d1, n2), np.polymul(d2, n1)))


def _tidy(num, den):
    num, den = _trim(num), _trim(den)
    if not np.any(num):
        return np.zeros(1), np.ones(1)
    return _cancel_s(num, den)


def _cancel_s(num, den):
    """Cancel common factors of s (roots at zero) of num and den."""
    while len(num) > 1 and len(den) > 1 and num[-1] == 0.0 and den[-1] == 0.0:
        num, den = num[:-1], den[:-1]
    return num, den


@dataclass
class Realisation:
    """F = d0·δ + d1·δ' + d2·δ'' + C·x,  x' = A·x + B·δ."""

    d: np.ndarray  # (d0, d1, d2)
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray

    @property
    def n_states(self) -> int:
        return self.A.shape[0]


def realise(tree, values: dict) -> Realisation:
    """State-space realisation of G(s) = s·Y(s) for the given element values."""
    return realise_admittance(*admittance(tree, values))


def realise_admittance(num, den) -> Realisation:
    """State-space realisation of G(s) = s·Y(s) for an admittance Y = num/den (polynomials in s)."""
    num = np.polymul(num, [1.0, 0.0])
    num, den = _cancel_s(_trim(num), _trim(den))
    if not np.any(num):
        return Realisation(np.zeros(3), np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)))
    if not np.any(den):
        raise NetworkError("network has an undefined admittance (check for zero-valued elements in series)")
    lead = den[0]
    num, den = num / lead, den / lead
    q, r = np.polydiv(num, den)
    q = _trim(q)
    if len(q) > 3:
        raise NetworkError("network transfer function has a polynomial part above s² (not a k/c/b network)")
    d = np.zeros(3)
    d[: len(q)] = q[::-1]
    n = len(den) - 1
    r = np.concatenate([np.zeros(max(0, n - len(r))), r])[-n:] if n > 0 else np.zeros(0)
    if n == 0 or not np.any(r):
        return Realisation(d, np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)))
    # controllable canonical form of r(s)/den(s), den monic of degree n
    A = np.zeros((n, n))
    A[0, :] = -den[1:]
    if n > 1:
        A[1:, :-1] = np.eye(n - 1)
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    C = r.reshape(1, n)
    return Realisation(d, A, B, C)


def frequency_response(tree, values: dict, omega) -> np.ndarray:
    """Complex G(jω) = F/δ of the network [N/m] at angular frequencies ω [rad/s]."""
    num, den = admittance(tree, values)
    s = 1j * np.asarray(omega, dtype=float)
    return s * np.polyval(num, s) / np.polyval(den, s)


class FirstOrderHold:
    """Exact discretisation of x' = A x + B u for u linear over each step."""

    def __init__(self, A: np.ndarray, B: np.ndarray):
        self.A, self.B = A, B
        self._h = None

    def matrices(self, h: float):
        if h != self._h:
            n, m = self.B.shape
            M = np.zeros((n + 2 * m, n + 2 * m))
            M[:n, :n] = self.A * h
            M[:n, n:n + m] = self.B * h
            M[n:n + m, n + m:] = np.eye(m)
            from scipy.linalg import expm  # here, not at import: scipy.linalg costs an FMU ~0.2 s to load

            E = expm(M)
            self._phi = E[:n, :n]
            self._g0 = E[:n, n:n + m]  # response to u0 held
            self._g1 = E[:n, n + m:]  # response to the ramp (u1 - u0)
            self._h = h
        return self._phi, self._g0, self._g1

    def step(self, x: np.ndarray, u0, u1, h: float) -> np.ndarray:
        phi, g0, g1 = self.matrices(h)
        u0 = np.atleast_1d(u0)
        u1 = np.atleast_1d(u1)
        return phi @ x + g0 @ u0 + g1 @ (u1 - u0)


class HermiteHold:
    """Exact discretisation of x' = A x + B u for u the cubic over a step with u, u' given at both ends."""

    def __init__(self, A: np.ndarray, B: np.ndarray):
        self.A, self.B = A, B
        self._h = None

    def _matrices(self, h: float):
        if h != self._h:
            n = self.A.shape[0]
            M = np.zeros((n + 4, n + 4))  # states x, then u, u', u'', u''' (a chain of integrators)
            M[:n, :n] = self.A
            M[:n, n] = self.B[:, 0]
            M[n, n + 1] = M[n + 1, n + 2] = M[n + 2, n + 3] = 1.0
            from scipy.linalg import expm  # here, not at import (see FirstOrderHold)

            E = expm(M * h)
            self._phi, self._gam, self._h = E[:n, :n], E[:n, n:], h
        return self._phi, self._gam

    def step(self, x: np.ndarray, u0: float, r0: float, u1: float, r1: float, h: float) -> np.ndarray:
        """x at the step's end; u goes from u0 (rate r0) to u1 (rate r1) as a cubic."""
        phi, gam = self._matrices(h)
        d2 = (6.0 * (u1 - u0) - 2.0 * h * (2.0 * r0 + r1)) / (h * h)
        d3 = (12.0 * (u0 - u1) + 6.0 * h * (r0 + r1)) / (h ** 3)
        return phi @ x + gam @ np.array([u0, r0, d2, d3])


class NetworkForce:
    """The force of a network for one strut: F = d0·δ + d1·δ' + d2·δ'' + C·x [N, tension
    positive], its internal states x integrated exactly for δ linear over each step."""

    def __init__(self, text: str, values: dict, letters: str = "kcb", allowed=None):
        tree = parse(text, letters)
        names = elements(tree)
        if allowed is not None:
            unknown = [n for n in names if n not in allowed]
            if unknown:
                raise NetworkError(f"network {_q(text)}: unknown element(s) {unknown}; "
                                   f"available: {', '.join(allowed)}")
        self.tree = tree
        self.real = realise(tree, values)
        self.d0, self.d1, self.d2 = (float(v) for v in self.real.d)
        self.C = self.real.C[0] if self.real.n_states else np.zeros(0)
        self.hold = HermiteHold(self.real.A, self.real.B) if self.real.n_states else None
        self.x = np.zeros(self.real.n_states)
        self.delta_prev = 0.0
        self.rate_prev = 0.0
        self.h = H_FIRST
        self._imp_h = None

    def impedance(self) -> tuple[float, float, float]:
        """(K [N/m], C [N·s/m], B [kg]) the network shows over a step (see cosim_kernel.impedance):
        the direct terms d0, d1, d2 and the state modes that settle within the last step."""
        if self._imp_h != self.h:
            r = self.real
            self._imp = imp.step_impedance(r.d, r.A, r.B, r.C, self.h)
            self._imp_h = self.h
        return self._imp

    @property
    def uses_acceleration(self) -> bool:
        return self.d2 != 0.0

    def force(self, d: float, dv: float, da: float) -> float:
        f = self.d0 * d + self.d1 * dv + self.d2 * da
        if self.hold is not None:
            f += float(self.C @ self.x)
        return f

    def start(self, delta: float, rate: float) -> None:
        """The extension [m] and its rate [m/s] at the start."""
        self.delta_prev, self.rate_prev = delta, rate

    def step(self, delta_end: float, rate_end: float, h: float) -> None:
        """Advance the states over a step at whose end δ = ``delta_end``, δ' = ``rate_end``."""
        if self.hold is not None:
            self.x = self.hold.step(self.x, self.delta_prev, self.rate_prev, delta_end, rate_end, h)
        self.delta_prev, self.rate_prev = delta_end, rate_end
        self.h = h

    def state(self):
        return self.x.copy(), self.delta_prev, self.rate_prev

    def restore(self, s) -> None:
        self.x = np.array(s[0], dtype=float)
        self.delta_prev, self.rate_prev = s[1], s[2]
