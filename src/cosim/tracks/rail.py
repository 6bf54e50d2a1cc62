"""Rail track generators: random irregularities (FRA classes 1–6, German low/high
interference), curve transitions and the GM/TT0088 lateral kink.

Rail track CSV columns (all optional but ``distance``; see ``cosim.tracks.track``):
``y`` lateral alignment [m] (positive left), ``z`` vertical profile [m],
``cl`` cross-level [m] (left rail minus right), ``gauge`` gauge widening [m],
``curvature`` [1/m] (positive for a curve to the left) and ``cant`` [m] (left
rail raised above the right; positive in a left curve).  The orchestrator feeds
each wheelset the columns at its own distance.

Spectra (reference-data.md): FRA, S(Ω) = k·A·Ωc² / (Ω²(Ω² + Ωc²)) [cm²/(rad/m)],
k = 0.25, Ωc = 0.8245 rad/m; German, S(Ω) = A·Ωc² / ((Ω² + Ωr²)(Ω² + Ωc²))
[m²/(rad/m)], Ωc = 0.8246, Ωr = 0.0206 rad/m, and cross-level
S_c(Ω) = (A_v/b²)·Ωc²·Ω² / ((Ω² + Ωr²)(Ω² + Ωc²)(Ω² + Ωs²)) [rad²/(rad/m)],
Ωs = 0.438 rad/m, b = 0.75 m.  Synthesis: r(s) = Σ sqrt(2·S(Ω_j)·ΔΩ)·cos(Ω_j·s + θ_j)
with θ_j uniform (seeded) over the wavelength band.
"""
from __future__ import annotations

import numpy as np

from cosim.errors import CosimError
from cosim.tracks import Track
from cosim.tracks.track import samples

FRA_OMEGA_C = 0.8245
FRA_K = 0.25
FRA_AV = {1: 1.2107, 2: 1.0181, 3: 0.6816, 4: 0.5376, 5: 0.2095, 6: 0.0339}  # cm²·rad/m
FRA_AA = {1: 3.3634, 2: 1.2107, 3: 0.4128, 4: 0.3027, 5: 0.0762, 6: 0.0339}  # cm²·rad/m
GERMAN = {"low": {"A_v": 4.032e-7, "A_a": 2.119e-7}, "high": {"A_v": 1.080e-6, "A_a": 6.125e-7}}  # m²·rad/m
GER_OMEGA_C, GER_OMEGA_R, GER_OMEGA_S, GER_B = 0.8246, 0.0206, 0.438, 0.75


def psd_fra(omega, A: float) -> np.ndarray:
    """FRA one-sided PSD [m²/(rad/m)] at Ω [rad/m] for A [cm²·rad/m]."""
    w = np.asarray(omega, float)
    return 1e-4 * FRA_K * A * FRA_OMEGA_C ** 2 / (w ** 2 * (w ** 2 + FRA_OMEGA_C ** 2))


def psd_german(omega, A: float) -> np.ndarray:
    """German vertical/alignment PSD [m²/(rad/m)] at Ω [rad/m]."""
    w2 = np.asarray(omega, float) ** 2
    return A * GER_OMEGA_C ** 2 / ((w2 + GER_OMEGA_R ** 2) * (w2 + GER_OMEGA_C ** 2))


def psd_german_crosslevel(omega, A_v: float) -> np.ndarray:
    """German cross-level angle PSD [rad²/(rad/m)]."""
    w2 = np.asarray(omega, float) ** 2
    return (A_v / GER_B ** 2) * GER_OMEGA_C ** 2 * w2 / (
        (w2 + GER_OMEGA_R ** 2) * (w2 + GER_OMEGA_C ** 2) * (w2 + GER_OMEGA_S ** 2))


def synthesise(psd, length: float, ds: float, wavelengths: tuple[float, float], rng) -> np.ndarray:
    """Samples at s = 0, ds, … length of a random profile with one-sided PSD ``psd(Ω)``."""
    n = int(round(length / ds))
    d_omega = 2 * np.pi / length  # whole periods over the length: the RMS is exact
    j = np.arange(n // 2 + 1)
    omega = j * d_omega
    lo, hi = 2 * np.pi / wavelengths[1], 2 * np.pi / wavelengths[0]
    if hi > np.pi / ds:
        raise CosimError(f"shortest wavelength {wavelengths[0]} m needs ds <= {wavelengths[0] / 2} m, got {ds}")
    band = (omega >= lo) & (omega <= hi)
    amp = np.zeros(len(j))
    amp[band] = np.sqrt(2.0 * psd(omega[band]) * d_omega)
    phase = rng.uniform(0.0, 2 * np.pi, len(j))
    r = np.fft.irfft(0.5 * n * amp * np.exp(1j * phase), n)
    return np.append(r, r[0])


def irregular(spectrum: str = "fra", level="6", length: float = 5000.0, ds: float = 0.25,
              wavelengths: tuple[float, float] = (3.0, 120.0), seed: int = 1, curvature: float = 0.0,
              cant: float = 0.0) -> Track:
    """Random alignment y, vertical z and (German) cross-level cl over a straight or curved track.

    ``spectrum`` "fra" with ``level`` 1–6, or "german" with ``level`` "low"/"high".  FRA
    gives no cross-level spectrum here, so its ``cl`` column is zero.
    """
    rng = np.random.default_rng(seed)
    s = np.arange(samples(length, ds, f"{spectrum} track") + 1) * ds
    cols = {}
    if spectrum == "fra":
        try:
            c = int(level)
            A_v, A_a = FRA_AV[c], FRA_AA[c]
        except (ValueError, KeyError):
            raise CosimError(f"FRA class {level!r}: expected 1, 2, 3, 4, 5 or 6") from None
        cols["y"] = synthesise(lambda w: psd_fra(w, A_a), length, ds, wavelengths, rng)
        cols["z"] = synthesise(lambda w: psd_fra(w, A_v), length, ds, wavelengths, rng)
        cols["cl"] = np.zeros_like(s)
    elif spectrum == "german":
        if level not in GERMAN:
            raise CosimError(f"German spectrum {level!r}: expected 'low' or 'high' (interference)")
        A = GERMAN[level]
        cols["y"] = synthesise(lambda w: psd_german(w, A["A_a"]), length, ds, wavelengths, rng)
        cols["z"] = synthesise(lambda w: psd_german(w, A["A_v"]), length, ds, wavelengths, rng)
        cols["cl"] = 2 * GER_B * synthesise(lambda w: psd_german_crosslevel(w, A["A_v"]), length, ds,
                                            wavelengths, rng)
    else:
        raise CosimError(f"spectrum {spectrum!r}: expected 'fra' or 'german'")
    cols["gauge"] = np.zeros_like(s)
    cols["curvature"] = np.full_like(s, curvature)
    cols["cant"] = np.full_like(s, cant)
    return Track(s, cols, {k: ("1/m" if k == "curvature" else "m") for k in cols})


def curve_transition(radius: float = 200.0, cant: float = 0.1, transition: float = 40.0, lead: float = 100.0,
                     curve: float = 100.0, ds: float = 0.5, direction: str = "right") -> Track:
    """Straight ``lead`` [m], a linear transition of curvature 0 → 1/radius and cant 0 → ``cant``
    over ``transition`` [m] (003 §4.3.1: 200 m, 100 mm, 40 m), then ``curve`` [m] of steady curve."""
    if radius <= 0 or transition <= 0:
        raise CosimError("curve: radius and transition must be > 0 m")
    sign = -1.0 if direction == "right" else 1.0
    total = lead + transition + curve
    samples(total, ds, "curve")
    s = np.unique(np.concatenate([np.arange(0.0, total + ds / 2, ds), [lead, lead + transition, total]]))
    ramp = np.clip((s - lead) / transition, 0.0, 1.0)
    cols = {"y": np.zeros_like(s), "z": np.zeros_like(s), "cl": np.zeros_like(s), "gauge": np.zeros_like(s),
            "curvature": sign * ramp / radius, "cant": sign * ramp * cant}
    return Track(s, cols, {k: ("1/m" if k == "curvature" else "m") for k in cols})


def lateral_kink(radius: float = 600.0, cant: float = 0.128, amplitude: float = 0.0117, span: float = 6.0,
                 at: float = 200.0, length: float = 400.0, ds: float = 0.1, direction: str = "right") -> Track:
    """GM/TT0088 lateral kink inside a steady curve (003 §4.3.2): a ramped lateral deflection of
    ``amplitude`` [m] up over span/2 and back over span/2 (gradient 2·amplitude/span = 0.0039 rad),
    starting at ``at`` [m], in a curve of ``radius`` [m] with ``cant`` [m] from the start."""
    sign = -1.0 if direction == "right" else 1.0
    samples(length, ds, "kink")
    if not (0.0 <= at and at + span <= length):
        raise CosimError(f"kink: from --at {at:g} m over --span {span:g} m it does not lie on the track "
                         f"0–{length:g} m (--length)")
    s = np.unique(np.concatenate([np.arange(0.0, length + ds / 2, ds), [at, at + span / 2, at + span]]))
    tri = amplitude * np.clip(1.0 - np.abs(s - at - span / 2) / (span / 2), 0.0, 1.0)
    cols = {"y": -sign * tri, "z": np.zeros_like(s), "cl": np.zeros_like(s), "gauge": np.zeros_like(s),
            "curvature": np.full_like(s, sign / radius), "cant": np.full_like(s, sign * cant)}
    return Track(s, cols, {k: ("1/m" if k == "curvature" else "m") for k in cols})
