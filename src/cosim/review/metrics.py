"""Comfort, road-holding and track-safety metrics of the papers and standards (pure functions).

Signals in (numpy arrays, SI units), numbers out; uses nothing else of cosim.

- Frequency weightings ISO 2631-1 Wk (vertical) and Wd (horizontal), and Wb (vertical, EN 12299 /
  ISO 2631-4), as analog transfer functions (:func:`weighting_response`) and as digital filters
  (:func:`weighting_sos`, bilinear transform of each factor prewarped at its own corner).
- Weighted RMS (ISO 2631-1), EN 12299 N_MV, Sperling's Wz, Welch PSD.
- Settling time (2 % definition of the 002 paper), dynamic tyre load, suspension working space.
- Wear number Tγ and the wheelset ΣY against GM/TT0088's W/3 + 10 kN (003 paper §4.3.2).
"""
from __future__ import annotations

import numpy as np

# ISO 2631-1 Table A.2 (Wk, Wd) and EN 12299 / ISO 2631-4 (Wb): corner frequencies [Hz] and Q factors.
# f1, f2: band limits (2nd-order Butterworth high/low pass); f3, f4, Q4: acceleration-velocity
# transition; f5, Q5, f6, Q6: upward step (None: no step).
WEIGHTINGS = {
    "Wk": dict(f1=0.4, f2=100.0, f3=12.5, f4=12.5, Q4=0.63, f5=2.37, Q5=0.91, f6=3.35, Q6=0.91),
    "Wd": dict(f1=0.4, f2=100.0, f3=2.0, f4=2.0, Q4=0.63, f5=None, Q5=None, f6=None, Q6=None),
    "Wb": dict(f1=0.4, f2=100.0, f3=16.0, f4=16.0, Q4=0.63, f5=2.5, Q5=0.8, f6=4.0, Q6=0.8),
}


def _weighting(name: str) -> dict:
    try:
        return WEIGHTINGS[name]
    except KeyError:
        raise ValueError(f"unknown weighting {name!r}: expected one of {', '.join(WEIGHTINGS)}") from None


def weighting_sections(name: str) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """The weighting's analog factors as (numerator, denominator) polynomials in s [rad/s]
    (highest power first) with each factor's corner ω0 [rad/s]: band-limiting high and low
    pass (Q = 1/√2), transition Ht = (1 + s/ω3)/(1 + s/(Q4 ω4) + s²/ω4²) and upward step
    Hs = (s² + s ω5/Q5 + ω5²)/(s² + s ω6/Q6 + ω6²), whose gain is 1 at high frequency (the
    normalisation that gives ISO 2631-1's tabulated Wk, e.g. 0.482 at 1 Hz)."""
    p = _weighting(name)
    w = {k: 2 * np.pi * v for k, v in p.items() if k.startswith("f") and v is not None}
    q1 = 1 / np.sqrt(2)
    secs = [(np.array([1.0, 0.0, 0.0]), np.array([1.0, w["f1"] / q1, w["f1"] ** 2]), w["f1"]),
            (np.array([w["f2"] ** 2]), np.array([1.0, w["f2"] / q1, w["f2"] ** 2]), w["f2"]),
            (np.array([w["f4"] ** 2 / w["f3"], w["f4"] ** 2]), np.array([1.0, w["f4"] / p["Q4"], w["f4"] ** 2]),
             w["f4"])]
    if p["f5"] is not None:
        secs.append((np.array([1.0, w["f5"] / p["Q5"], w["f5"] ** 2]),
                     np.array([1.0, w["f6"] / p["Q6"], w["f6"] ** 2]), w["f6"]))
    return secs


def weighting_response(name: str, f) -> np.ndarray:
    """Complex analog weighting W(j 2π f) at frequencies ``f`` [Hz] (dimensionless)."""
    s = 2j * np.pi * np.asarray(f, dtype=float)
    h = np.ones_like(s)
    for b, a, _ in weighting_sections(name):
        h = h * np.polyval(b, s) / np.polyval(a, s)
    return h


def weighting_sos(name: str, fs: float) -> np.ndarray:
    """Digital weighting filter at sample rate ``fs`` [Hz] as second-order sections.

    Each analog factor is discretised by the bilinear transform prewarped at its own corner,
    so every corner lands where the standard puts it.  Within 0.5 dB of the analog weighting
    over 0.5–80 Hz needs fs ≥ 1 kHz (0.12 dB at 80 Hz at 1 kHz; 0.03 dB at 2 kHz); at 500 Hz
    the error reaches 0.5 dB at 80 Hz, and a log sampled below 2·80 Hz cannot reach 80 Hz at all."""
    from scipy.signal import bilinear_zpk, tf2zpk, zpk2sos

    sos = []
    for b, a, w0 in weighting_sections(name):
        if w0 >= np.pi * fs:
            raise ValueError(f"{name}: corner {w0 / 2 / np.pi:g} Hz is above the Nyquist frequency {fs / 2:g} Hz")
        z, p, k = tf2zpk(b, a)
        k_warp = w0 / np.tan(w0 / (2 * fs))  # bilinear s = k_warp (z-1)/(z+1), exact at w0
        zd, pd, kd = bilinear_zpk(z, p, k, k_warp / 2)
        sos.append(zpk2sos(zd, pd, kd)[0])
    return np.array(sos)


def weight(x, fs: float, name: str) -> np.ndarray:
    """Acceleration ``x`` [m/s²] sampled at ``fs`` [Hz] filtered by the weighting ``name`` (causal)."""
    from scipy.signal import sosfilt

    return sosfilt(weighting_sos(name, fs), np.asarray(x, dtype=float))


def weighted_rms(x, fs: float, name: str = "Wk") -> float:
    """ISO 2631-1 frequency-weighted RMS acceleration a_w [m/s²] of ``x`` [m/s²] at ``fs`` [Hz]."""
    y = weight(x, fs, name)
    return float(np.sqrt(np.mean(y * y))) if y.size else float("nan")


def n_mv(ax, ay, az, fs: float, window: float = 5.0) -> float:
    """EN 12299 mean comfort, standard (simplified) method, N_MV (dimensionless):
    6·sqrt((a_XP95^Wd)² + (a_YP95^Wd)² + (a_ZP95^Wb)²), where a^W_95 is the 95th percentile
    of the RMS values over consecutive ``window`` [s] (5 s in the standard; 60 of them in
    5 min) of the floor acceleration [m/s²] weighted Wd (x, y) or Wb (z).  ``ax``, ``ay``,
    ``az`` sampled at ``fs`` [Hz]; a direction not measured may be given as zeros."""
    n = int(round(window * fs))
    parts = []
    for x, w in ((ax, "Wd"), (ay, "Wd"), (az, "Wb")):
        y = weight(x, fs, w)
        m = y.size // n
        if m < 1:
            raise ValueError(f"N_MV needs at least one {window:g} s window; the signal lasts {y.size / fs:g} s")
        r = np.sqrt(np.mean(y[: m * n].reshape(m, n) ** 2, axis=1))
        parts.append(np.percentile(r, 95))
    return float(6.0 * np.sqrt(sum(p * p for p in parts)))


def sperling_b(f, direction: str = "vertical") -> np.ndarray:
    """Sperling's frequency weighting B(f) for acceleration in cm/s² (f [Hz]); lateral is 1.25× vertical."""
    f = np.asarray(f, dtype=float)
    b = 0.588 * np.sqrt((1.911 * f ** 2 + (0.25 * f ** 2) ** 2)
                        / ((1 - 0.277 * f ** 2) ** 2 + (1.563 * f - 0.0368 * f ** 3) ** 2))
    if direction == "lateral":
        return 1.25 * b
    if direction != "vertical":
        raise ValueError(f"direction must be 'vertical' or 'lateral', not {direction!r}")
    return b


def sperling_wz(a, fs: float, direction: str = "vertical", band: tuple[float, float] = (0.5, 30.0)) -> float:
    """Sperling's ride index Wz (dimensionless) of an acceleration ``a`` [m/s²] at ``fs`` [Hz].

    A single harmonic of amplitude A [cm/s²] at f gives Wz = (A³ B(f)³)^(1/10); a record is
    split into its Fourier components (amplitude spectrum of the whole record, no window) in
    ``band`` [Hz], and their contributions add as Wz = (Σ A_i³ B(f_i)³)^(1/10).  A harmonic
    with a whole number of periods in the record falls on one line exactly."""
    a = np.asarray(a, dtype=float) * 100.0  # cm/s²
    n = a.size
    spec = np.fft.rfft(a - a.mean())
    amp = 2.0 * np.abs(spec) / n
    f = np.fft.rfftfreq(n, 1.0 / fs)
    sel = (f >= band[0]) & (f <= band[1])
    return float(np.sum((amp[sel] * sperling_b(f[sel], direction)) ** 3) ** 0.1)


def psd(x, fs: float, segment: float | None = None):
    """Welch power spectral density of ``x`` at ``fs`` [Hz], Hann windows of ``segment`` [s]
    (default: an eighth of the record) with 50 % overlap.  Returns (f [Hz], PSD [unit²/Hz])."""
    from scipy.signal import welch

    x = np.asarray(x, dtype=float)
    nper = x.size // 8 if segment is None else int(round(segment * fs))
    return welch(x, fs=fs, nperseg=max(8, min(x.size, nper)))


def settling_time(t, y, y_final: float | None = None, fraction: float = 0.02) -> float:
    """Settling time [s] (002 paper): t_s = min{T0 : |y(t) − y(∞)| < 0.02·max|y| for all t > T0},
    measured from ``t[0]``.  ``y_final`` defaults to the mean of the last 2 % of the samples.
    Returns NaN when the response never settles within the record."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if y_final is None:
        y_final = float(np.mean(y[-max(1, y.size // 50):]))
    outside = np.nonzero(np.abs(y - y_final) >= fraction * np.max(np.abs(y)))[0]
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last == y.size - 1:
        return float("nan")
    return float(t[last + 1] - t[0])


def train_settling_time(t, responses, fraction: float = 0.02) -> float:
    """Settling time [s] of a train: the last of its responses (one per car, columns of
    ``responses``) to settle, each by :func:`settling_time` about zero."""
    r = np.asarray(responses, dtype=float).reshape(len(t), -1)
    return float(max(settling_time(t, r[:, k], 0.0, fraction) for k in range(r.shape[1])))


def j0(settling_times) -> float:
    """002 eq. 2: J0 = the mean settling time [s] over the speeds (one t_s per speed); NaN if
    any response did not settle."""
    return float(np.mean(np.asarray(settling_times, dtype=float)))


def h2_norm_from_step(t, y, step: float, tail: float = 0.1, tolerance: float = 1e-3) -> float:
    """H2 norm of the system from an input u to an output w, from y = dw/dt logged after a step of
    ``step`` in u at ``t[0]``: y/step is then the impulse response of u → w, and ‖T‖₂ = √∫(y/step)² dt
    (trapezoid).  The 002 paper's J1 is this norm from the track's vertical profile [m] to the car
    body's vertical velocity [m/s]: y the body's vertical acceleration [m/s²] after a vertical step.
    Raises ValueError when the response has not decayed: more than ``tolerance`` of the integral
    in the last ``tail`` of the record."""
    if not step:
        raise ValueError("the step height must not be 0")
    t = np.asarray(t, dtype=float)
    g = (np.asarray(y, dtype=float) / float(step)) ** 2
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(t))])
    total = float(cum[-1])
    late = total - float(np.interp(t[-1] - tail * (t[-1] - t[0]), t, cum))
    if total > 0.0 and late > tolerance * total:
        raise ValueError(f"the response has not decayed by t = {t[-1]:g} s ({100 * late / total:.2g} % of the "
                         f"integral in the last {100 * tail:g} % of the record); run longer")
    return float(np.sqrt(total))


def dynamic_tyre_load(force, static: float = 0.0) -> float:
    """Dynamic tyre load [N]: RMS of the tyre force [N] about its static value ``static`` [N]
    (cosim's ``tyre.load`` is already the perturbation about static, so static = 0)."""
    d = np.asarray(force, dtype=float) - static
    return float(np.sqrt(np.mean(d * d)))


def working_space(deflection) -> dict:
    """Suspension working space from the relative displacement [m]: peak |δ| and RMS δ [m]."""
    d = np.asarray(deflection, dtype=float)
    return {"peak": float(np.max(np.abs(d))), "rms": float(np.sqrt(np.mean(d * d)))}


def wear_number(t_x, gamma_x, t_y, gamma_y) -> np.ndarray:
    """Wear number Tγ = T_x·γ_x + T_y·γ_y [N] of one wheel: creep forces T [N] times creepages γ [-]
    (the energy dissipated in the contact patch per metre run)."""
    return (np.asarray(t_x, dtype=float) * np.asarray(gamma_x, dtype=float)
            + np.asarray(t_y, dtype=float) * np.asarray(gamma_y, dtype=float))


def sum_y_limit(axle_load: float) -> float:
    """GM/TT0088 limit of the lateral track force per axle, Y_max = W/3 + 10 kN [N], for the
    static axle load W [N] (003 paper eq. 4: W = 96 kN gives 42 kN)."""
    return axle_load / 3.0 + 10e3


def moving_average(x, n: int) -> np.ndarray:
    """Trailing moving average over ``n`` samples (the first n−1 outputs average what is there)."""
    x = np.asarray(x, dtype=float)
    n = max(1, int(n))
    c = np.concatenate([[0.0], np.cumsum(x)])
    k = np.arange(1, x.size + 1)
    lo = np.maximum(k - n, 0)
    return (c[k] - c[lo]) / (k - lo)


def sum_y(lateral_forces, dt: float, speed: float, axle_load: float, distance: float = 2.0) -> dict:
    """Wheelset ΣY check (003 paper §4.3.2, GM/TT0088): the sum of the lateral wheel–rail forces
    of one axle [N] (one array per wheel, sampled every ``dt`` [s]) filtered by a moving average
    over ``distance`` [m] (2 m; window = distance/(speed·dt) samples at ``speed`` [m/s]), its peak
    |ΣY| [N], the limit W/3 + 10 kN for the axle load ``axle_load`` [N] and their ratio."""
    total = np.sum([np.asarray(f, dtype=float) for f in lateral_forces], axis=0)
    n = max(1, int(round(min(distance / (speed * dt), total.size))))  # at most the whole record
    filt = moving_average(total, n)
    pk = float(np.max(np.abs(filt)))
    lim = sum_y_limit(axle_load)
    return {"peak": pk, "limit": lim, "ratio": pk / lim, "window_samples": n, "filtered": filt}
