"""Plots of logged runs (matplotlib, Agg): time-series overlays, Welch PSDs and frequency
responses, with units from the logs' modelDescriptions, one line per run and a legend."""
from __future__ import annotations

import io
from collections import Counter
from pathlib import Path

import numpy as np

from cosim.review import analysis, metrics
from cosim.errors import CosimError
from cosim.files import check_target, writing
from cosim.logs import read, units
from cosim.logs.reader import check_count, check_window
from cosim.patterns import matches

KINDS = ("time", "psd", "frf")
MAX_OVERLAID = 100  # logs drawn in one plot or report (each is held in memory; beyond, no legend reads)
MAX_DRAWN = 1e150  # |value| of a drawn signal (its square, in a PSD, must stay a double)
MAX_PANELS = 100  # signals of one figure, a panel each (a taller image is beyond what a PNG viewer shows)
F_LOWEST = 0.5  # [Hz] the lowest mode a PSD must resolve by default (a car body's bounce is about 1 Hz)
FLOOR = 1e-8  # PSD axes end this far below the peak (80 dB), not at the numerical floor
NO_CONTENT = 1e-6  # an FRF is not drawn where the input's auto-spectrum is below this share of its peak


def _mpl():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams["svg.fonttype"] = "none"  # SVG text stays text (searchable, editable)

    return plt


def load_runs(paths, patterns=None, t_range=None):
    """Read the logs (only the signals matching ``patterns``); returns [(label, LogData, units)].
    Labels are the file stems, made unique with the parent folder when two stems agree."""
    check_count(paths, MAX_OVERLAID, "plotted together")
    return list(iter_runs(paths, patterns, t_range))


def iter_runs(paths, patterns=None, t_range=None):
    """:func:`load_runs` one log at a time: (label, LogData, units) for each path, each read when
    it is asked for."""
    stems = Counter(Path(p).stem for p in paths)
    for p in paths:
        stem = Path(p).stem
        label = stem if stems[stem] == 1 else f"{Path(p).parent.name}/{stem}"
        check_window(p, t_range)
        d = read(p, signals=patterns, t_range=t_range, attachments=True)
        yield label, d, units(d.metadata, d.attachments)


def _names(runs, patterns) -> list[str]:
    names = [n for n in runs[0][1].signals if all(n in d.signals for _, d, _ in runs[1:])]
    if patterns:  # keep the order the user gave
        names = [n for p in patterns for n in names if matches(n, p)]
        names = list(dict.fromkeys(names))
    if not names:
        raise CosimError(f"no signal matches {' '.join(patterns or ['*'])} in every log")
    if len(names) > MAX_PANELS:
        raise CosimError(f"--signals {' '.join(patterns or ['*'])[:80]}: {len(names)} signals match; a plot shows "
                         f"at most {MAX_PANELS}, one panel each (narrow the patterns, or plot in parts)")
    return names


def pretty_unit(unit: str) -> str:
    """A unit as printed: m/s2 -> m/s², N.s/m -> N·s/m, m2/Hz -> m²/Hz."""
    import re

    unit = re.sub(r"(?<=[A-Za-z)])\^?2\b", "²", unit)
    unit = re.sub(r"(?<=[A-Za-z)])\^?3\b", "³", unit)
    return unit.replace(".", "·") if re.fullmatch(r"[A-Za-z]+(\.[A-Za-z]+)+(/.*)?", unit) else unit


def _label(name: str, unit: str) -> str:
    return f"{name} [{pretty_unit(unit)}]" if unit else name


def psd_segment(duration: float, segment: float | None = None) -> float:
    """Welch segment [s]: as given, else long enough for four bins below F_LOWEST (8 s), at most
    the record."""
    return segment if segment is not None else min(duration, 4.0 / F_LOWEST)


def figure(runs, patterns=None, kind: str = "time", segment: float | None = None):
    """A matplotlib figure of the runs' signals.  ``kind``: ``time`` (overlay against time),
    ``psd`` (Welch, ``segment`` [s]) or ``frf`` (the first matching signal is the input, each
    further one an output: H1 magnitude and phase)."""
    if kind not in KINDS:
        raise CosimError(f"plot kind {kind!r}: expected one of {', '.join(KINDS)}")
    plt = _mpl()
    names = _names(runs, patterns)
    if segment is not None and kind != "time":
        for label, d, _ in runs:
            dt = float(np.median(np.diff(d.time))) if d.time.size > 1 else 0.0
            if not 16 * dt <= segment <= d.time[-1] - d.time[0]:
                raise CosimError(f"--segment {segment:g}: expected from 16 samples ({16 * dt:g} s) to the "
                                 f"record's {d.time[-1] - d.time[0]:g} s ({label})")
    if kind == "frf":
        return _frf_figure(plt, runs, names, segment)
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 2.6 * len(names) + 0.6), squeeze=False,
                             sharex=(kind == "time"))
    seg = None
    for ax, name in zip(axes[:, 0], names):
        unit = next((u.get(name) for _, _, u in runs if u.get(name)), "")
        peak = 0.0
        for label, d, _ in runs:
            t, x = d.time, d[name]
            big = np.abs(x[np.isfinite(x)])
            if big.size and big.max() > MAX_DRAWN:
                raise CosimError(f"{name} ({label}): reaches {big.max():.3g}, beyond what can be drawn ({MAX_DRAWN:g}; "
                                 f"a run stops once a signal passes 1e100)")
            if kind == "time":
                ax.plot(t, x, label=label, lw=1)
            else:
                if t.size < 16:
                    raise CosimError(f"{name}: too few samples for a PSD")
                seg = psd_segment(float(t[-1] - t[0]), segment)
                f, p = metrics.psd(x, 1.0 / float(np.median(np.diff(t))), seg)
                ax.loglog(f[1:], p[1:], label=label, lw=1)
                peak = max(peak, float(np.max(p[1:])) if p.size > 1 else 0.0)
        if kind == "time":
            ax.set_ylabel(_label(name, unit))
            ax.set_title(name, fontsize="medium")
        else:
            u = pretty_unit(unit)
            ax.set_ylabel(f"PSD [({u})²/Hz]" if unit else "PSD [1/Hz]")
            ax.set_title(f"{name}: Welch PSD, {seg:.3g} s Hann segments (Δf = {1 / seg:.3g} Hz)", fontsize="medium")
            if peak > 0:
                ax.set_ylim(bottom=peak * FLOOR)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    axes[-1, 0].set_xlabel("time [s]" if kind == "time" else "frequency [Hz]")
    fig.suptitle(("Time histories" if kind == "time" else "Power spectral densities") + ": "
                 + ", ".join(label for label, _, _ in runs), fontsize="medium")
    fig.tight_layout()
    return fig


def _input_spectrum(t, x, segment):
    """The input's auto-spectrum on the FRF's frequencies (the same segments as frf_h1)."""
    from scipy.signal import welch

    x = np.asarray(x, dtype=float)
    if segment is None:
        return np.abs(np.fft.rfft(x - np.mean(x))) ** 2
    fs = 1.0 / float(np.median(np.diff(t)))
    return welch(x, fs=fs, nperseg=min(len(x), int(round(segment * fs))))[1]


def varies(x) -> bool:
    """Whether a signal changes over the record (relative to its size), i.e. can be an FRF's input."""
    x = np.asarray(x, dtype=float)
    return x.size > 1 and float(np.ptp(x)) > 1e-9 * max(float(np.max(np.abs(x))), 1e-300)


def _frf_figure(plt, runs, names, segment):
    """H1 magnitude, phase and coherence of each output over the first signal; frequencies where the
    input has no content are left out (with a warning)."""
    import warnings

    if len(names) < 2:
        raise CosimError("--kind frf needs an input signal and at least one output signal")
    inp, outs = names[0], names[1:]
    fig, axes = plt.subplots(3, len(outs), figsize=(6.4 * len(outs), 8), squeeze=False, sharex=True)
    for j, out in enumerate(outs):
        for label, d, _ in runs:
            if not varies(d[inp]):
                warnings.warn(f"{label}: {inp} is constant over the record (a step at its start?): it has no "
                              f"content at any frequency, so no response {out}/{inp} is drawn", stacklevel=2)
                continue
            f, H, coh = analysis.frf_h1(d.time, d[inp], d[out], segment=segment)
            sxx = _input_spectrum(d.time, d[inp], segment)
            keep = f > 0
            if sxx.size == f.size:
                content = sxx > NO_CONTENT * sxx[keep].max()
                if np.any(keep & ~content):
                    lost = f[keep & ~content]
                    warnings.warn(f"{label}: {inp} has no content at {lost.size} of {int(keep.sum())} frequencies "
                                  f"({lost.min():.3g}–{lost.max():.3g} Hz): the response {out}/{inp} is not "
                                  f"drawn there", stacklevel=2)
                keep &= content
            axes[0, j].loglog(f[keep], np.abs(H[keep]), label=label)
            axes[1, j].semilogx(f[keep], np.degrees(np.angle(H[keep])), label=label)
            axes[2, j].semilogx(f[keep], coh[keep], label=label)
        ui, uo = pretty_unit(runs[0][2].get(inp, "")), pretty_unit(runs[0][2].get(out, ""))
        axes[0, j].set_title(f"{out} / {inp}: H1" + (f", {segment:g} s segments" if segment else
                                                      ", whole record"), fontsize="medium")
        axes[0, j].set_ylabel("magnitude" + (f" [{uo}/{ui}]" if uo or ui else ""))
        axes[1, j].set_ylabel("phase [°]")
        axes[2, j].set_ylabel("coherence")
        axes[2, j].set_ylim(0, 1.05)
        axes[2, j].set_xlabel("frequency [Hz]")
        if axes[0, j].lines:
            axes[0, j].legend()
        for ax in axes[:, j]:
            ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return fig


def save(fig, out, inputs=()) -> Path:
    """Write ``fig`` to a PNG or SVG file (by its suffix), never onto one of ``inputs``."""
    out = Path(out)
    fmt = out.suffix.lower().lstrip(".")
    if fmt not in ("png", "svg"):
        raise CosimError(f"{out}: the plot file must end in .png or .svg")
    try:
        with writing(out, inputs, "plot") as tmp:
            fig.savefig(tmp, format=fmt, dpi=110)
    finally:
        _mpl().close(fig)
    return out


def png_bytes(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    _mpl().close(fig)
    return buf.getvalue()


def plot(paths, patterns, kind: str = "time", out="plot.png", t_range=None, segment=None) -> Path:
    """``cosim plot``: overlay the signals matching ``patterns`` of every log in ``paths``."""
    runs = load_runs(paths, patterns, t_range)
    inputs = [(p, f"the log {p} being plotted") for p in paths]
    check_target(out, inputs, "plot")
    return save(figure(runs, patterns, kind, segment), out, inputs)
