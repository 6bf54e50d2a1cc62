"""Input extrapolation over a communication step: weights on the last three points and their history."""
from __future__ import annotations

import numpy as np


def extrapolation_weights(order: int, th: np.ndarray) -> np.ndarray:
    """Weights (3, n) on the values at t_n, t_{n-1}, t_{n-2} giving the value at t_n + θh."""
    w = np.zeros((3, len(th)))
    if order == 0:
        w[0] = 1.0
    elif order == 1:
        w[0], w[1] = 1.0 + th, -th
    else:  # Newton backward differences: u + θ∇u + θ(θ+1)/2 ∇²u
        q = 0.5 * th * (th + 1.0)
        w[0], w[1], w[2] = 1.0 + th + q, -th - 2.0 * q, q
    return w


class UnevenWeights:
    """:func:`uneven_weights` for fixed use points θ (per input), kept while h, h0, h1 stay: a step
    controller changes h rarely."""

    def __init__(self, theta: np.ndarray):
        self.theta, self.key, self.w = theta, None, None

    def __call__(self, order: int, h: float, h0: float, h1: float) -> np.ndarray:
        key = (order, h, h0, h1) if order else (0,)
        if key != self.key:
            self.key, self.w = key, uneven_weights(order, self.theta * h, h0, h1)
        return self.w


def uneven_weights(order: int, s: np.ndarray, h0: float, h1: float) -> np.ndarray:
    """Weights (3, n) on the values at t_n, t_{n-1} = t_n − h0, t_{n-2} = t_{n-1} − h1 giving the
    value at t_n + s (s [s] per input): the Newton form on an uneven history."""
    w = np.zeros((3, len(s)))
    if order == 0:
        w[0] = 1.0
    elif order == 1:
        w[0], w[1] = 1.0 + s / h0, -s / h0
    else:
        w[0] = (s + h0) * (s + h0 + h1) / (h0 * (h0 + h1))
        w[1] = -s * (s + h0 + h1) / (h0 * h1)
        w[2] = s * (s + h0) / (h1 * (h0 + h1))
    return w


class InputPredictor:
    """The history of the driven inputs for their extrapolation over a step.

    A ring of rows (u_n, u_{n-1}, u_{n-2}) with the weights rotated with it; small systems use
    one dense product (cheaper than multiply + reduce: numpy call overhead)."""

    def __init__(self, buf, in_slots, W):
        nin = len(in_slots)
        self.hist = np.empty((3, nin))
        self.hist[:] = buf[in_slots]
        self.rows = [self.hist[0], self.hist[1], self.hist[2]]
        self.flat = self.hist.reshape(-1)
        self.wrot = np.empty((3, 3, nin))
        for r in range(3):
            self.wrot[r, r], self.wrot[r, (r - 1) % 3], self.wrot[r, (r - 2) % 3] = W[0], W[1], W[2]
        self.dense = [np.hstack([np.diag(self.wrot[r, j]) for j in range(3)]) for r in range(3)] \
            if nin <= 64 else None
        self.tmp = np.empty((3, nin))
        self.W = W

    def reweighted(self, W) -> "InputPredictor":
        """The same history with other weights (a step of another length)."""
        other = object.__new__(InputPredictor)
        other.__dict__.update(self.__dict__)
        nin = self.hist.shape[1]
        other.wrot = np.empty((3, 3, nin))
        for r in range(3):
            other.wrot[r, r], other.wrot[r, (r - 1) % 3], other.wrot[r, (r - 2) % 3] = W[0], W[1], W[2]
        other.dense = [np.hstack([np.diag(other.wrot[r, j]) for j in range(3)]) for r in range(3)] \
            if self.dense is not None else None
        other.tmp = np.empty((3, nin))
        other.W = W
        return other
