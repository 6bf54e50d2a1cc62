"""Plots of logged runs (matplotlib, Agg): time-series overlays, Welch PSDs and frequency
responses, with units from the logs' modelDescriptions, one line per run and a legend."""
from __future__ import annotations

import fnmatch
import io
from pathlib import Path

import numpy as np

from cosim.review import analysis, metrics
from cosim.errors import CosimError
from cosim.logs import read, units

KINDS = ("time", "psd", "frf")


def _mpl():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams["svg.fonttype"] = "none"  # SVG text stays text (searchable, editable)

    return plt


def load_runs(paths, patterns=None, t_range=None):
    """Read the logs (only the signals matching ``patterns``); returns [(label, LogData, units)].
    Labels are the file stems, made unique with the parent folder when two stems agree."""
    runs = []
    stems = [Path(p).stem for p in paths]
    for p, stem in zip(paths, stems):
        label = stem if stems.count(stem) == 1 else f"{Path(p).parent.name}/{stem}"
        d = read(p, signals=patterns, t_range=t_range, attachments=True)
        runs.append((label, d, units(d.metadata, d.attachments)))
    return runs


def _names(runs, patterns) -> list[str]:
    names = [n for n in runs[0][1].signals if all(n in d.signals for _, d, _ in runs[1:])]
    if patterns:  # keep the order the user gave
        names = [n for p in patterns for n in names if fnmatch.fnmatchcase(n, p)]
        names = list(dict.fromkeys(names))
    if not names:
        raise CosimError(f"no signal matches {' '.join(patterns or ['*'])} in every log")
    return names


def _label(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit else name


def figure(runs, patterns=None, kind: str = "time", segment: float | None = None):
    """A matplotlib figure of the runs' signals.  ``kind``: ``time`` (overlay against time),
    ``psd`` (Welch, ``segment`` [s]) or ``frf`` (the first matching signal is the input, each
    further one an output: H1 magnitude and phase)."""
    if kind not in KINDS:
        raise CosimError(f"plot kind {kind!r}: expected one of {', '.join(KINDS)}")
    plt = _mpl()
    names = _names(runs, patterns)
    if kind == "frf":
        if len(names) < 2:
            raise CosimError("--kind frf needs an input signal and at least one output signal")
        inp, outs = names[0], names[1:]
        fig, axes = plt.subplots(2, len(outs), figsize=(6.4 * len(outs), 6), squeeze=False, sharex=True)
        for j, out in enumerate(outs):
            for label, d, _ in runs:
                t = d.time
                f, H, _ = analysis.frf_h1(t, d[inp], d[out], segment=segment)
                keep = f > 0
                axes[0, j].loglog(f[keep], np.abs(H[keep]), label=label)
                axes[1, j].semilogx(f[keep], np.degrees(np.angle(H[keep])), label=label)
            ui, uo = runs[0][2].get(inp, ""), runs[0][2].get(out, "")
            axes[0, j].set_ylabel(f"|{out} / {inp}|" + (f" [{uo}/{ui}]" if uo or ui else ""))
            axes[1, j].set_ylabel("phase [deg]")
            axes[1, j].set_xlabel("frequency [Hz]")
            axes[0, j].legend()
            for ax in axes[:, j]:
                ax.grid(True, which="both", alpha=0.3)
        fig.tight_layout()
        return fig
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 2.6 * len(names) + 0.6), squeeze=False,
                             sharex=(kind == "time"))
    for ax, name in zip(axes[:, 0], names):
        unit = next((u.get(name) for _, _, u in runs if u.get(name)), "")
        for label, d, _ in runs:
            t, x = d.time, d[name]
            if kind == "time":
                ax.plot(t, x, label=label, lw=1)
            else:
                if t.size < 16:
                    raise CosimError(f"{name}: too few samples for a PSD")
                f, p = metrics.psd(x, 1.0 / float(np.median(np.diff(t))), segment)
                ax.loglog(f[1:], p[1:], label=label, lw=1)
        if kind == "time":
            ax.set_ylabel(_label(name, unit))
        else:
            ax.set_ylabel(f"PSD {name}\n[({unit})²/Hz]" if unit else f"PSD {name} [1/Hz]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    axes[-1, 0].set_xlabel("time [s]" if kind == "time" else "frequency [Hz]")
    fig.tight_layout()
    return fig


def save(fig, out) -> Path:
    """Write ``fig`` to a PNG or SVG file (by its suffix)."""
    out = Path(out)
    fmt = out.suffix.lower().lstrip(".")
    if fmt not in ("png", "svg"):
        raise CosimError(f"{out}: the plot file must end in .png or .svg")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, format=fmt, dpi=110)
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
    return save(figure(runs, patterns, kind, segment), out)
