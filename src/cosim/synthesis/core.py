"""synthesize(): pick and run a synthesis method, check the result."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import foster_cauer as fc
from .bott_duffin import synthesize_bd
from .minimal import MAX_ELEMENTS, MAX_REACTIVE, _freqs, is_regular, synthesize_minimal
from .positive_real import NotPositiveReal, check_positive_real
from .rational import Rational, reduce
from .tree import Element, count, impedance, leaves

METHODS = ("auto", "foster1", "foster2", "cauer1", "cauer2", "bott-duffin", "minimal")
CHECK_RTOL = 1e-6


@dataclass
class Realisation:
    """A network tree realising Z, the method used, its element count and notes."""

    tree: object
    method: str
    elements: int
    notes: str = ""


def _constant(Z: Rational):
    if Z.degree == 0:
        r = Z.num[0] / Z.den[0]
        if r == 0:
            raise ValueError("Z = 0 is a short circuit: no elements to synthesise")
        if r < 0:
            raise NotPositiveReal(f"Z = {r:.6g} < 0 is a negative resistance: not positive-real")
        return Element("R", float(r))
    return None


def _check(Z: Rational, tree, method: str, notes: str) -> Realisation:
    bad = [e for e in leaves(tree) if not (e.value > 0 and np.isfinite(e.value))]
    if bad:
        raise ValueError(f"{method}: element {bad[0].kind} = {bad[0].value:.3g} is not positive "
                         "(numerical trouble)")
    w = _freqs(Z)
    with np.errstate(all="ignore"):
        zt, z = impedance(tree, 1j * w), Z(1j * w)
        ok = np.isfinite(z) & (np.abs(z) > 0)  # skip 0/0 at cancelled factors and exact zeros
        err = float(np.max(np.abs(zt[ok] / z[ok] - 1), initial=0.0))
    if not err <= CHECK_RTOL:
        raise ValueError(f"{method}: the network found matches Z only to {err:.2g} relative (numerical trouble)")
    c = count(tree)
    kinds = ", ".join(f"{n} {k}" for k, n in c.items() if n)
    return Realisation(tree, method, len(leaves(tree)), f"{notes}; {kinds}; max relative error {err:.1e}".lstrip("; "))


def synthesize(Z: Rational, method: str = "auto") -> Realisation:
    """A series-parallel R/L/C network whose impedance [Ω] is Z(s).

    method: 'auto', 'foster1', 'foster2', 'cauer1', 'cauer2', 'bott-duffin' or 'minimal'."""
    if method not in METHODS:
        raise ValueError(f"unknown synthesis method {method!r}; use one of {', '.join(METHODS)}")
    Z = Rational(Z.num, Z.den)
    Zr = reduce(Z)
    if Zr.degree > 0:
        check_positive_real(Zr)
    note = f"common factors cancelled (degree {Z.degree} -> {Zr.degree})" if Zr.degree < Z.degree else ""
    with np.errstate(all="ignore"):  # overflow in a bad realisation is caught by its checks, not warned of
        real = _synthesize(Zr, method, Z)
    if note:
        real.notes = f"{note}; {real.notes}"
    return real


def _synthesize(Z: Rational, method: str, Z_orig: Rational) -> Realisation:
    """synthesize() on Z with common factors cancelled; checked against Z_orig."""
    def _done(Z_, tree, method_, notes):
        return _check(Z_orig, tree, method_, notes)

    r = _constant(Z)
    if r is not None:
        return _done(Z, r, method if method != "auto" else "R", "constant")
    cls = fc.classify(Z)
    if method in fc.FORMS:
        return _done(Z, fc.FORMS[method](Z), method, f"{cls} function")
    if method == "bott-duffin":
        return _done(Z, synthesize_bd(Z), method, "preamble + Bott-Duffin")
    if method == "minimal":
        return _done(Z, synthesize_minimal(Z), method, "fewest elements (≤ 5, ≤ 2 reactive)")
    if cls in ("LC", "RC", "RL"):
        best = min(((len(leaves(f(Z))), i, name) for i, (name, f) in enumerate(fc.FORMS.items())))
        return _done(Z, fc.FORMS[best[2]](Z), best[2], f"{cls} function: fewest-element canonical form")
    notes = []
    if Z.degree <= MAX_REACTIVE:
        if Z.degree == 2 and not is_regular(Z):
            notes.append("non-regular biquadratic: no series-parallel network with two reactive elements "
                         "(Jiang & Smith 2011)")
        else:
            try:
                return _done(Z, synthesize_minimal(Z), "minimal", f"fewest elements (≤ {MAX_ELEMENTS})")
            except ValueError as e:
                notes.append(str(e))
    try:
        return _done(Z, synthesize_bd(Z), "bott-duffin", "; ".join(notes + ["preamble + Bott-Duffin"]))
    except (ValueError, np.linalg.LinAlgError) as e:
        raise ValueError(f"auto: no realisation found for this degree-{Z.degree} positive-real function "
                         f"(not LC/RC/RL, {'regular' if Z.degree <= 2 and is_regular(Z) else 'not regular'}): {e}") \
            from None
