"""Acceleration of the implicit coupling iteration (the fixed point x = H(x) of the interface).

As in preCICE, the coupling scheme (:mod:`cosim.coupling.implicit`) asks an accelerator
for the next interface guess from the current one ``x`` and the value ``xt``
the coupled system returned for it (``xt = H(x)``, residual ``r = xt - x``).

* :class:`ConstantRelaxation` — x ← x + ω r.
* :class:`Aitken` — dynamic relaxation factor from the last two residuals.
* :class:`IQNILS` — interface quasi-Newton with an inverse Jacobian from least
  squares over secant pairs (Degroote et al. 2009), reusing the pairs of the
  last ``reuse`` time steps, with QR filtering of near-dependent columns.

Interface values have mixed units (m, m/s, m/s², N); every scheme works on
values divided by a per-variable ``scale`` the coupling scheme supplies.
"""
from __future__ import annotations

from collections import deque

import numpy as np


class ConstantRelaxation:
    def __init__(self, relaxation: float = 0.5, **_):
        self.omega = float(relaxation)

    def start_step(self) -> None:
        pass

    def next(self, x, xt, scale):
        return x + self.omega * (xt - x)

    def end_step(self) -> None:
        pass


class Aitken:
    def __init__(self, relaxation: float = 0.5, **_):
        self.omega0 = float(relaxation)
        self.omega = self.omega0
        self._r_prev = None

    def start_step(self) -> None:
        self._r_prev = None
        self.omega = self.omega0

    def next(self, x, xt, scale):
        r = (xt - x) / scale
        if self._r_prev is not None:
            dr = r - self._r_prev
            den = float(dr @ dr)
            if den > 0.0:
                self.omega = -self.omega * float(self._r_prev @ dr) / den
        self._r_prev = r
        return x + self.omega * (xt - x)

    def end_step(self) -> None:
        pass


class IQNILS:
    def __init__(self, relaxation: float = 0.1, reuse: int = 8, filter: float = 1e-10, **_):
        self.omega0 = float(relaxation)
        self.reuse = int(reuse)
        self.eps = float(filter)
        self._old: deque = deque(maxlen=max(self.reuse, 1))  # (V, W) columns of earlier steps
        self._old_enabled = self.reuse > 0
        self._V: list = []
        self._W: list = []
        self._prev = None

    def start_step(self) -> None:
        self._V, self._W, self._prev = [], [], None

    def next(self, x, xt, scale):
        r = (xt - x) / scale
        xts = xt / scale
        if self._prev is not None:
            r_prev, xt_prev = self._prev
            self._V.insert(0, r - r_prev)
            self._W.insert(0, xts - xt_prev)
        self._prev = (r, xts)
        V, W = list(self._V), list(self._W)
        if self._old_enabled:
            for Vo, Wo in self._old:
                V += Vo
                W += Wo
        n = len(x)
        V, W = V[:n], W[:n]
        if not V:
            return x + self.omega0 * (xt - x)
        Vm, Wm = np.column_stack(V), np.column_stack(W)
        # QR filter: drop the columns that add (almost) nothing, newest kept first; all of one
        # pass's weak columns go at once (one QR per pass, not per column: with 70+ interface
        # unknowns and reused columns, column-by-column filtering cost seconds per step)
        keep = list(range(Vm.shape[1]))
        while keep:
            Q, R = np.linalg.qr(Vm[:, keep])
            d = np.abs(np.diag(R))
            bad = np.flatnonzero(d < self.eps * max(1.0, float(np.linalg.norm(Vm[:, keep[0]]))))
            if not bad.size:
                break
            bad_set = set(int(b) for b in bad)
            keep = [k for i, k in enumerate(keep) if i not in bad_set]
        if not keep:
            return x + self.omega0 * (xt - x)
        alpha = np.linalg.solve(R, -(Q.T @ r))  # least squares min |V α + r| through the reduced QR
        return (xts + Wm[:, keep] @ alpha) * scale

    def end_step(self) -> None:
        if self._old_enabled and self._V:
            self._old.appendleft((list(self._V), list(self._W)))


SCHEMES = {"constant": ConstantRelaxation, "aitken": Aitken, "iqn-ils": IQNILS}


def make(spec: dict | None):
    """An accelerator from ``{"name": ..., "relaxation": ..., "reuse": ...}`` (default IQN-ILS)."""
    spec = dict(spec or {})
    name = spec.pop("name", "iqn-ils")
    return SCHEMES[name](**spec)
