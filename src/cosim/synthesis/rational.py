"""Rational functions N(s)/D(s), coefficients highest power first."""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np


def trim(p, tol: float = 0.0) -> np.ndarray:
    """Drop leading coefficients with |c| <= tol·max|p| (exact zeros by default)."""
    p = np.atleast_1d(np.asarray(p, dtype=float))
    if p.size == 0:
        return np.zeros(1)
    lim = tol * np.max(np.abs(p))
    nz = np.flatnonzero(np.abs(p) > lim)
    return p[nz[0]:].copy() if nz.size else np.zeros(1)


def degree(p) -> int:
    """Degree of a trimmed polynomial (-1 for the zero polynomial)."""
    p = trim(p)
    return -1 if not np.any(p) else p.size - 1


@dataclass
class Rational:
    """Z(s) = num(s)/den(s); coefficients highest power first."""

    num: np.ndarray
    den: np.ndarray

    def __post_init__(self):
        self.num, self.den = trim(self.num), trim(self.den)
        if not np.any(self.den):
            raise ValueError("denominator is zero")

    def __call__(self, s):
        s = np.asarray(s, dtype=complex)
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    @property
    def degree(self) -> int:
        """McMillan degree (max of the degrees; common factors are not cancelled)."""
        return max(degree(self.num), degree(self.den))

    def is_zero(self) -> bool:
        return not np.any(self.num)

    def inverse(self) -> "Rational":
        if self.is_zero():
            raise ZeroDivisionError("1/Z of Z = 0")
        return Rational(self.den, self.num)

    def normalised(self) -> "Rational":
        """The same function with max|coefficient| of the denominator = 1 and den[0] > 0."""
        k = np.max(np.abs(self.den)) * np.sign(self.den[0])
        return Rational(self.num / k, self.den / k)

    def __str__(self) -> str:
        return " ".join(f"{c:.10g}" for c in self.num) + " / " + " ".join(f"{c:.10g}" for c in self.den)


MAX_DEGREE = 20  # of a rational function cosim synthesises (beyond, the roots are lost in rounding)


def parse_rational(text: str) -> Rational:
    """'n_m … n_0 / d_n … d_0' (spaces or commas) -> Rational."""
    if text.count("/") != 1:
        raise ValueError("expected 'numerator coefficients / denominator coefficients'")
    parts = text.split("/")
    try:
        num, den = ([float(x) for x in re.split(r"[\s,]+", p.strip()) if x] for p in parts)
    except ValueError:
        raise ValueError("expected numbers separated by spaces or commas on each side of '/'") from None
    if not num or not den:
        raise ValueError("empty numerator or denominator")
    if not any(num) or not any(den):
        raise ValueError("the function is zero" if any(den) else "the denominator is zero")
    if len(num) > MAX_DEGREE + 1 or len(den) > MAX_DEGREE + 1:
        raise ValueError(f"{max(len(num), len(den))} coefficients: expected at most {MAX_DEGREE + 1} "
                         f"(degree {MAX_DEGREE}) on each side")
    scale = max(abs(c) for c in num + den)
    if not all(np.isfinite(num + den)) or not 1e-100 < scale < 1e100:
        raise ValueError("expected finite coefficients, the largest between 1e-100 and 1e100")
    return Rational(np.array(num), np.array(den))


def cancel_root(p, r: float) -> np.ndarray:
    """p(s)/(s - r) for a real root r of p, remainder dropped."""
    q, _ = np.polydiv(p, [1.0, -r])
    return trim(q)


def reduce(Z: Rational, tol: float = 1e-9) -> Rational:
    """Cancel common roots of num and den: pairs closer than tol·max(|Re r|, 1e-3 |r|), so that
    Z changes by about tol relative (a root pair near the jω axis must be much closer).
    Unchanged when nothing cancels; otherwise rebuilt from the remaining roots."""
    num, den = trim(Z.num), trim(Z.den)
    if degree(num) < 1 or degree(den) < 1:
        return Z
    rn, rd = list(np.roots(num)), list(np.roots(den))
    cancelled = False
    i = 0
    while i < len(rn):
        a = rn[i]
        if not rd:
            break
        d = np.abs(np.array(rd) - a)
        j = int(np.argmin(d))
        if d[j] <= tol * max(abs(a.real), 1e-3 * abs(a)) or d[j] == 0.0:
            rn.pop(i)
            rd.pop(j)
            cancelled = True
        else:
            i += 1
    if not cancelled:
        return Z
    pn = np.real(np.poly(rn)) if rn else np.ones(1)
    pd = np.real(np.poly(rd)) if rd else np.ones(1)
    return Rational(num[0] * pn, den[0] * pd)
