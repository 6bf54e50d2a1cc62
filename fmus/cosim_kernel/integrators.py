"""Integrators for the FMUs' own steps: RK4 for mechanical sub-steps, and the exact step of a
linear second-order system (a body with the impedance of its attachments)."""
from __future__ import annotations

import math

import numpy as np

MAX_SUBSTEPS = 100_000  # sub-steps in one communication step; beyond it a step would hang


def substeps(h: float, dt_max: float, what: str) -> int:
    """Sub-steps of at most ``dt_max`` [s] across a step of ``h`` [s]: at least one, refused
    (ValueError naming ``what``) beyond MAX_SUBSTEPS."""
    n = h / dt_max if dt_max > 0 else math.inf
    if not n <= MAX_SUBSTEPS:
        raise ValueError(f"{what} needs sub-steps of {dt_max:.3g} s: {n:.3g} of them in a step of "
                         f"{h:g} s, more than {MAX_SUBSTEPS}: a smaller communication step or another value is needed")
    return max(1, math.ceil(n))


def rk4_second_order(acc, t: float, x: float, v: float, dt: float) -> tuple[float, float]:
    """One classical Runge-Kutta step of x' = v, v' = acc(t, x, v); returns (x, v) at t + dt."""
    a1 = acc(t, x, v)
    x2, v2 = x + 0.5 * dt * v, v + 0.5 * dt * a1
    a2 = acc(t + 0.5 * dt, x2, v2)
    x3, v3 = x + 0.5 * dt * v2, v + 0.5 * dt * a2
    a3 = acc(t + 0.5 * dt, x3, v3)
    x4, v4 = x + dt * v3, v + dt * a3
    a4 = acc(t + dt, x4, v4)
    return (x + dt / 6 * (v + 2 * v2 + 2 * v3 + v4),
            v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4))


class LinearStep:
    """Exact step of M q'' + C q' + K q = g with g held over the step (M, C, K: n×n [SI]).

    ``set(M, C, K, h)`` computes the step's matrices ``phi``, ``gam`` (a matrix exponential):
    (q, q')_end = phi·(q, q') + gam·g; ``folded`` folds a body's own K, C into them.  Callers recompute only when M, C, K or h change."""

    def __init__(self, n: int, cache: int = 8):
        self.n = n
        self.h = None
        self._cache: dict = {}  # (h, M, C, K) -> (phi, gam), newest last: a step controller returns to its steps
        self._cache_size = cache

    def set(self, M, C, K, h: float) -> None:
        key = (h, M.tobytes(), C.tobytes(), K.tobytes())
        hit = self._cache.pop(key, None)
        if hit is None:
            hit = self._exact(M, C, K, h)
        self._cache[key] = hit
        if len(self._cache) > self._cache_size:
            del self._cache[next(iter(self._cache))]
        self.phi, self.gam, self.h = hit[0], hit[1], h

    def _exact(self, M, C, K, h: float):
        n = self.n
        Mi = np.linalg.inv(M)
        X = np.zeros((3 * n, 3 * n))
        X[:n, n:2 * n] = np.eye(n)
        X[n:2 * n, :n] = -Mi @ K
        X[n:2 * n, n:2 * n] = -Mi @ C
        X[n:2 * n, 2 * n:] = Mi
        from scipy.linalg import expm  # here, not at import: scipy.linalg costs an FMU ~0.2 s to load

        E = expm(X * h)
        return E[:2 * n, :2 * n], E[:2 * n, 2 * n:]

    def folded(self, K, C, G) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) with (q, q')_end = A·(q, q') + B·f when g = G·f + K·q + C·q' (after ``set``): a body
        whose held force is its inputs' sum plus its own impedance steps with two products."""
        return self.phi + self.gam @ np.hstack([K, C]), self.gam @ G
