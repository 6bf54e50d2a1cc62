"""Pure signal metrics (numpy arrays in, numbers out).  Uses nothing else of cosim."""
from __future__ import annotations

import numpy as np


def is_uniform(t) -> bool:
    """Whether the times ``t`` [s] are equally spaced (a fixed-step log, whose last step may be shorter
    to land on the stop time; a run by tolerance's is not)."""
    d = np.diff(np.asarray(t, dtype=float))
    if d.size < 2:
        return True
    h = np.median(d)
    return bool(np.allclose(d[:-1], h, rtol=1e-6, atol=1e-12) and d[-1] <= h * (1 + 1e-6))


MAX_UNIFORM = 200_000  # points of a variable-step log resampled onto a uniform grid


def uniform(t, *signals, dt: float | None = None):
    """(t_u, [x_u, …], dt): the signals on an equally spaced grid, for the methods that need one (filters,
    spectra, realisation).  A uniform log is returned as it is; a variable-step log is interpolated by
    cubic splines onto steps of ``dt`` (default: its 10th-percentile step, but at most MAX_UNIFORM
    points) [s]."""
    t = np.asarray(t, dtype=float)
    xs = [np.asarray(x, dtype=float) for x in signals]
    if is_uniform(t):
        return t, xs, float(np.median(np.diff(t))) if t.size > 1 else 0.0
    from scipy.interpolate import CubicSpline

    keep = np.concatenate([[True], np.diff(t) > 0])  # a point logged twice (a stop) once
    t, xs = t[keep], [x[keep] for x in xs]
    d = np.diff(t)
    if dt is None:
        dt = max(min(float(np.percentile(d, 10)), float(np.median(d))), (t[-1] - t[0]) / MAX_UNIFORM)
    grid = t[0] + dt * np.arange(int(np.floor((t[-1] - t[0]) / dt * (1 + 1e-12))) + 1)
    return grid, [CubicSpline(t, x)(grid) for x in xs], dt


def rms(x, t=None) -> float:
    """Root mean square of ``x`` (same unit as x): of the samples, or over time (trapezoid) when the
    times ``t`` [s] are given and not equally spaced."""
    x = np.asarray(x, dtype=float)
    if not x.size:
        return float("nan")
    if t is not None and not is_uniform(t):
        t = np.asarray(t, dtype=float)
        x2 = x * x
        return float(np.sqrt(np.sum(0.5 * (x2[1:] + x2[:-1]) * np.diff(t)) / (t[-1] - t[0])))
    return float(np.sqrt(np.mean(x * x)))


def time_mean(x, t) -> float:
    """Mean of ``x`` over time (trapezoid; of the samples when ``t`` [s] is equally spaced)."""
    x = np.asarray(x, dtype=float)
    if is_uniform(t):
        return float(np.mean(x))
    t = np.asarray(t, dtype=float)
    return float(np.sum(0.5 * (x[1:] + x[:-1]) * np.diff(t)) / (t[-1] - t[0]))


def mean_rms(*signals, t=None) -> float:
    """Mean of the RMS values of several signals: the 003 paper's ride comfort, the average of the
    RMS carbody lateral accelerations at floor level above each bogie [m/s²] (over time with ``t``)."""
    return float(np.mean([rms(x, t) for x in signals])) if signals else float("nan")


def peak(x) -> float:
    """Largest absolute value of ``x``."""
    x = np.asarray(x, dtype=float)
    return float(np.max(np.abs(x))) if x.size else float("nan")


def peak_to_peak(x) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.ptp(x)) if x.size else float("nan")


def j1(body_acceleration, t=None) -> float:
    """Passenger comfort index J1 of the 000 paper: RMS body vertical acceleration [m/s²] (over time
    with the times ``t`` [s])."""
    return rms(body_acceleration, t)


def settling_time(t, y, final: float | None = None, fraction: float = 0.02) -> float:
    """Settling time [s] of an impulse or free response (002 paper): the last time |y − y(∞)| is
    at least ``fraction`` of max |y|, from the start of the window."""
    from cosim.review.metrics import settling_time as ts

    return ts(t, y, final, fraction)


def h2_step(t, y, step: float) -> float:
    """H2 norm from a step input of height ``step`` to the integral of ``y`` (002 J1: y the car
    body's vertical acceleration [m/s²] after a vertical track step of ``step`` m)."""
    from cosim.review.metrics import h2_norm_from_step

    return h2_norm_from_step(t, y, step)


def _era(Y: np.ndarray, dt: float, rows: int, tol: float, max_order: int = 40):
    """Eigensystem realisation of free-response samples Y (N, p): continuous poles [1/s]."""
    N, p = Y.shape
    cols = N - rows
    if cols < rows:
        return np.zeros(0, complex)
    H0 = np.empty((rows * p, cols - 1))
    H1 = np.empty((rows * p, cols - 1))
    for i in range(rows):
        H0[i * p:(i + 1) * p] = Y[i:i + cols - 1].T
        H1[i * p:(i + 1) * p] = Y[i + 1:i + cols].T
    U, s, Vt = np.linalg.svd(H0, full_matrices=False)
    n = int(np.sum(s > tol * s[0]))
    n = max(1, min(n, max_order))
    Si = np.diag(1.0 / np.sqrt(s[:n]))
    A = Si @ U[:, :n].T @ H1 @ Vt[:n].T @ Si
    z = np.linalg.eigvals(A)
    z = z[np.abs(z) > 1e-12]
    return np.log(z.astype(complex)) / dt


MAX_ERA_SAMPLES = 4000  # a longer record is decimated first: the Hankel matrices grow with its square


def _at_most(t, Y, n: int):
    """A uniform record (t, Y (N, p)) decimated by a zero-phase FIR anti-alias filter to at most ``n``
    samples (stages of at most 10×)."""
    from scipy.signal import decimate

    while len(t) > n:
        q = min(10, -(-len(t) // n))
        Y = decimate(Y, q, ftype="fir", axis=0, zero_phase=True)
        t = t[::q][: len(Y)]
    return t, Y


def poles(t, signals, tol: float = 1e-6, f_min: float = 0.2, f_max: float | None = None,
          skip: float = 0.25, max_order: int = 40) -> np.ndarray:
    """Oscillatory poles σ + jω [1/s] of a free response, growing or decaying.

    ``signals`` (N, p) at the times ``t`` [s] (resampled when not uniform), each scaled to unit peak; the first
    ``skip`` fraction of the record is dropped.  Eigensystem realisation with two Hankel
    sizes; a pole is kept when both agree on it within 1 % and its frequency lies in
    [f_min, f_max] Hz (default f_max: 0.3 × the sample rate).  Sorted by decreasing σ.
    """
    t = np.asarray(t, dtype=float)
    Y = np.asarray(signals, dtype=float)
    if Y.ndim == 1:
        Y = Y[:, None]
    if not is_uniform(t):
        t, cols, _ = uniform(t, *Y.T)
        Y = np.column_stack(cols)
    keep = t >= t[0] + skip * (t[-1] - t[0])
    t, Y = t[keep], Y[keep]
    t, Y = _at_most(t, Y, MAX_ERA_SAMPLES)
    Y = Y / np.maximum(np.abs(Y).max(axis=0), 1e-300)
    dt = float(np.median(np.diff(t)))
    f_max = 0.3 / dt if f_max is None else f_max
    a = _era(Y, dt, len(Y) // 3, tol, max_order)
    b = _era(Y, dt, len(Y) // 4, tol, max_order)
    good = [s for s in a if s.imag > 0 and f_min <= s.imag / (2 * np.pi) <= f_max
            and np.any(np.abs(b - s) < 0.01 * abs(s))]
    return np.array(sorted(good, key=lambda s: -s.real), dtype=complex)


def identify_modes(t, signals, tol: float = 1e-6, levels: int = 4, window: int = 600):
    """Modal frequencies [Hz] and damping ratios from a free or step response.

    ``signals`` (N, p) at the times ``t`` [s] (a variable-step log is resampled: :func:`uniform`); each
    signal's final value
    (mean of its last 2 %) is removed, so a step response is treated as the free response
    about its new equilibrium.  Eigensystem realisation (ERA) runs at several rates (the
    record decimated by 8 per level with a zero-phase FIR anti-alias filter) so that a
    wheel-rail mode decaying in milliseconds and a body mode of 1 Hz are both resolved; a
    level keeps the modes it resolves (1.5/T_window ≤ f ≤ 0.3 f_sample) that two Hankel sizes
    agree on.  Returns a list of dicts {frequency_hz, damping_ratio, level} sorted by frequency.
    """
    from scipy.signal import decimate

    t = np.asarray(t, dtype=float)
    Y = np.asarray(signals, dtype=float)
    if Y.ndim == 1:
        Y = Y[:, None]
    if not is_uniform(t):
        t, cols, _ = uniform(t, *Y.T)
        Y = np.column_stack(cols)
    dt = float(np.median(np.diff(t)))
    tail = max(1, len(t) // 50)
    Y = Y - Y[-tail:].mean(axis=0)
    Y = Y / np.maximum(np.abs(Y).max(axis=0), 1e-300)  # equal weight to every signal
    found = []
    cur, cur_dt = Y, dt
    for level in range(levels):
        if level:
            if len(cur) < 8 * 60:
                break
            cur = decimate(cur, 8, ftype="fir", axis=0, zero_phase=True)
            cur_dt *= 8
            cur = cur[8:]  # drop the filter's start-up
        seg = cur[: min(window, len(cur))]
        if len(seg) < 60:
            break
        T = len(seg) * cur_dt
        f_lo, f_hi = 1.5 / T, 0.3 / cur_dt
        rows = len(seg) // 3
        a = _era(seg, cur_dt, rows, tol)
        b = _era(seg, cur_dt, int(rows * 0.75), tol)
        for s in a:
            if s.imag <= 0:
                continue
            f, z = abs(s) / (2 * np.pi), -s.real / abs(s)
            if not (f_lo <= f <= f_hi and 0.0 < z < 1.0):
                continue
            ok = any(abs(abs(q) / (2 * np.pi) - f) < 0.005 * f and abs(-q.real / abs(q) - z) < 0.02 * max(z, 0.01)
                     for q in b if q.imag > 0)
            if ok and not any(abs(m["frequency_hz"] - f) < 0.02 * f for m in found):
                found.append({"frequency_hz": float(f), "damping_ratio": float(z), "level": level})
    return sorted(found, key=lambda m: m["frequency_hz"])


def frf_h1(t, x, y, segment: float | None = None):
    """H1 estimate of the frequency response y/x from uniformly sampled signals.

    ``segment`` [s]: Welch cross- and auto-spectra with Hann windows of that length and 50 %
    overlap (averaging for noisy steady excitation); None: the whole record as one segment
    without a window, exact for a record that starts and ends at rest (a tapered chirp), where
    a window would bias a stiffness seen through its inertance.  H1 = S_xy / S_xx is unbiased
    by noise on y.  Returns (f [Hz], H, coherence; coherence is 1 for a single segment)."""
    from scipy.signal import coherence, csd, welch

    t = np.asarray(t, dtype=float)
    if not is_uniform(t):
        t, (x, y), _ = uniform(t, x, y)
    fs = 1.0 / float(np.median(np.diff(t)))
    if segment is None:
        kw = dict(fs=fs, nperseg=len(t), window="boxcar", detrend=False)
    else:
        kw = dict(fs=fs, nperseg=min(len(t), int(round(segment * fs))))
    f, sxy = csd(x, y, **kw)
    _, sxx = welch(x, **kw)
    _, coh = coherence(x, y, **kw) if segment is not None else (None, np.ones(len(f)))
    with np.errstate(divide="ignore", invalid="ignore"):
        H = sxy / sxx
    return f, H, coh


def fit_parallel_kcb(f, H):
    """Least-squares k [N/m], c [N·s/m], b [kg] of a parallel spring-damper-inerter strut,
    G(jω) = k − b ω² + j c ω, fitted to the complex frequency response H [N/m] at f [Hz]
    (relative error weighting)."""
    w = 2 * np.pi * np.asarray(f, dtype=float)
    H = np.asarray(H, dtype=complex)
    wt = 1.0 / np.maximum(np.abs(H), 1e-300)
    A = np.zeros((2 * len(w), 3))
    A[: len(w), 0] = wt  # k (real part)
    A[: len(w), 2] = -w * w * wt  # b
    A[len(w):, 1] = w * wt  # c (imaginary part)
    rhs = np.concatenate([H.real * wt, H.imag * wt])
    k, c, b = np.linalg.lstsq(A, rhs, rcond=None)[0]
    return float(k), float(c), float(b)


def fit_admittance(f, H, order: int = 2, iterations: int = 20) -> tuple[np.ndarray, np.ndarray]:
    """A rational admittance Y(s) = N(s)/D(s) [N·s/m] of degree ``order`` over ``order`` fitted to a
    strut's measured dynamic stiffness H = F/x [N/m] at f [Hz] (Y = H/(jω)), by Sanathanan-Koerner
    iteration with relative weighting; returns (N, D), coefficients highest power first, D's first 1."""
    s = 2j * np.pi * np.asarray(f, dtype=float)
    Y = np.asarray(H, dtype=complex) / s
    scale = float(np.median(np.abs(s)))  # fit in s/scale: well-conditioned powers
    z = s / scale
    V = np.vander(z, order + 1)  # columns z^order ... z^0
    weight = 1.0 / np.abs(Y)
    for _ in range(iterations):
        A = np.hstack([V * weight[:, None], -(V * (Y * weight)[:, None])])
        _, _, vh = np.linalg.svd(np.vstack([A.real, A.imag]), full_matrices=False)
        x = vh[-1]
        num, den = x[: order + 1], x[order + 1:]
        weight = 1.0 / np.maximum(np.abs(np.polyval(den, z) * Y), 1e-300)
    powers = scale ** -np.arange(order, -1, -1.0)  # back from z = s/scale to s
    num, den = _snap(num * powers, s), _snap(den * powers, s)
    lead = den[np.flatnonzero(den)[0]]
    return num / lead, den / lead


def _snap(p: np.ndarray, s: np.ndarray, tol: float = 1e-4) -> np.ndarray:
    """Coefficients whose term stays below ``tol`` of the polynomial over the band set to 0 (a fitted
    d0 of 1e-6 is a spring's pole at s = 0, not a series damper of 1e11 N·s/m)."""
    p = p.copy()
    size = np.abs(np.polyval(p, s)).min()
    for k in range(len(p)):
        if np.abs(p[k] * s ** (len(p) - 1 - k)).max() < tol * size:
            p[k] = 0.0
    return p
