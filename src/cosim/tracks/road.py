"""Road profile generators in the distance domain: step, bump, sine and ISO 8608 random roads [m]."""
from __future__ import annotations

import numpy as np

from cosim.errors import CosimError
from cosim.tracks.track import ISO8608_CLASSES, ISO8608_N0, Track, samples


def step(height: float = 0.1, at: float = 0.0, length: float = 1000.0) -> Track:
    """A step of ``height`` [m] at distance ``at`` [m] (the height holds from ``at`` on)."""
    if at <= 0.0:
        return Track(np.array([0.0, length]), {"z": np.array([height, height])})
    return Track(np.array([0.0, at, at, length]), {"z": np.array([0.0, 0.0, height, height])})


def bump(height: float = 0.05, width: float = 2.0, at: float = 10.0, length: float = 200.0,
         ds: float = 0.01) -> Track:
    """A (1 − cos) bump of ``height`` [m] and ``width`` [m] starting at ``at`` [m]."""
    samples(length, ds, "bump")
    s = np.unique(np.concatenate([np.arange(0.0, length + ds / 2, ds), [at, at + width, length]]))
    z = np.where((s >= at) & (s <= at + width), 0.5 * height * (1 - np.cos(2 * np.pi * (s - at) / width)), 0.0)
    return Track(s, {"z": z})


def sine(amplitude: float = 0.02, wavelength: float = 10.0, length: float = 500.0, ds: float | None = None) -> Track:
    """z = amplitude · sin(2π s / wavelength)."""
    ds = ds or wavelength / 200.0
    samples(length, ds, "sine")
    s = np.arange(0.0, length + ds / 2, ds)
    return Track(s, {"z": amplitude * np.sin(2 * np.pi * s / wavelength)})


def iso8608(road_class: str | None = "C", G: float | None = None, length: float = 2000.0, ds: float = 0.05,
            n_min: float = 0.011, n_max: float = 2.83, waviness: float = 2.0, seed: int = 1) -> Track:
    """ISO 8608 random road: Gd(n) = G·(n/n0)^-w, n0 = 0.1 cycle/m, synthesised as a sum of
    cosines with amplitudes sqrt(2·Gd(n_j)·Δn) and uniformly random phases (seeded).

    ``G`` [m³] overrides ``road_class``; frequencies n_j = j/length lie in [n_min, n_max]
    cycle/m, so the track holds each component over whole periods (RMS exact over its length).
    """
    if G is None:
        if road_class not in ISO8608_CLASSES:
            raise CosimError(f"ISO 8608 class {road_class!r}: expected one of {', '.join(ISO8608_CLASSES)}")
        G = ISO8608_CLASSES[road_class]
    n_samples = samples(length, ds, "ISO 8608 road")
    if n_max > 0.5 / ds:
        raise CosimError(f"n_max {n_max} cycle/m is above the Nyquist limit {0.5 / ds:g} of ds = {ds} m")
    dn = 1.0 / length
    j = np.arange(n_samples // 2 + 1)
    n = j * dn
    band = (n >= n_min) & (n <= n_max)
    if not band.any():
        raise CosimError(f"ISO 8608 road: no frequency j/length = j·{dn:g} cycle/m lies in n_min–n_max = "
                         f"{n_min:g}–{n_max:g} cycle/m; give a longer track or a wider band")
    amp = np.zeros(len(j))
    amp[band] = np.sqrt(2.0 * G * (n[band] / ISO8608_N0) ** (-waviness) * dn)
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0.0, 2 * np.pi, len(j))
    spectrum = 0.5 * n_samples * amp * np.exp(1j * phase)
    z = np.fft.irfft(spectrum, n_samples)
    s = np.arange(n_samples + 1) * ds
    return Track(s, {"z": np.append(z, z[0])})


def psd_iso8608(n, G: float, waviness: float = 2.0) -> np.ndarray:
    """One-sided displacement PSD Gd(n) [m³] at spatial frequency n [cycle/m]."""
    return G * (np.asarray(n) / ISO8608_N0) ** (-waviness)
