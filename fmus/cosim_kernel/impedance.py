"""Impedance of a two-terminal element over a communication step: the K, C, B it reports.

Port convention (see the project's README, "Port convention"): an element that
exerts force F on a terminal also outputs that force's local derivatives with
respect to the terminal's own motion, as an impedance

    F ≈ F₀ − K·δx − C·δv − B·δa

(K [N/m], C [N·s/m], B [kg]; per axis ``<t>.<ax>.K/.C/.B``, and ``<t>.<ax>.K_<ax2>``
… for the coupling of axis ax's force to axis ax2's motion).  A body integrates its
step with its attachments' impedance, so its own coupling is implicit.

A linear element's force over its extension δ is G(s)·δ with

    G(s) = d0 + d1·s + d2·s² + C (sI − A)⁻¹ B         (the state part strictly proper).

Over a step of h, a state mode with pole p (|p|·h > ``FAST``) settles within the
step: it acts like its low-frequency expansion r/(s − p) ≈ −r/p − r·s/p² − r·s²/p³,
which joins K, C, B.  A slower mode stays in the element (integrated exactly there)
and reaches the body through the force the master extrapolates.  The implicit part
must be passive for the body's own integration to be stable, so a negative K, C or
B is left to the explicit part: the reported values are clipped at zero.
"""
from __future__ import annotations

import numpy as np

FAST = 1.0  # |p|·h above which a state mode counts as settled within a step
KINDS = ("K", "C", "B")


def step_impedance(d, A, B, C, h: float) -> tuple[float, float, float]:
    """(K, C, B) >= 0 of G(s) = d[0] + d[1] s + d[2] s² + C (sI − A)⁻¹ B over a step h [s]."""
    k, c, b = (float(x) for x in d)
    if A is not None and np.size(A) and h > 0.0:
        dk, dc, db = _fast_modes(np.atleast_2d(A), np.reshape(B, (-1, 1)), np.reshape(C, (1, -1)), h)
        k, c, b = k + dk, c + dc, b + db
    return max(k, 0.0), max(c, 0.0), max(b, 0.0)


def _fast_modes(A, B, C, h):
    """Low-frequency expansion (s⁰, s¹, s²) of the modes of C (sI − A)⁻¹ B faster than FAST/h."""
    lam, V = np.linalg.eig(A)
    if np.linalg.cond(V) > 1e10:  # defective (repeated poles): leave every mode to the element
        return 0.0, 0.0, 0.0
    left = np.linalg.solve(V, B)[:, 0]
    right = (C @ V)[0]
    r = right * left  # residues of the partial fractions r_i / (s − λ_i)
    fast = np.abs(lam) * h > FAST
    if not fast.any():
        return 0.0, 0.0, 0.0
    rf, pf = r[fast], lam[fast]
    return (float(np.real(np.sum(-rf / pf))), float(np.real(np.sum(-rf / pf ** 2))),
            float(np.real(np.sum(-rf / pf ** 3))))


def names(terminal: str, axes, pairs=(), pair_kinds=("K", "C")) -> list[tuple[str, str, str, str]]:
    """(variable name, kind, force axis, motion axis) of a terminal's impedance outputs or a port's
    inputs: the diagonal ``<t>.<ax>.K/.C/.B`` for every axis, and ``<t>.<ax>.K_<ax2>`` (and the other
    ``pair_kinds``) for each (ax, ax2) in ``pairs``."""
    out = [(f"{terminal}.{ax}.{q}", q, ax, ax) for ax in axes for q in KINDS]
    for ax, ax2 in pairs:
        out += [(f"{terminal}.{ax}.{q}_{ax2}", q, ax, ax2) for q in pair_kinds]
    return out


UNITS = {"K": "N/m", "C": "N.s/m", "B": "kg"}
