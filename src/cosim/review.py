"""Review of logs: per-signal statistics, CSV export, the flagship quarter-car table."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cosim import analysis
from cosim.errors import CosimError
from cosim.log import read


def stats_table(path, signals=None) -> list[dict]:
    data = read(path, signals=signals)
    rows = []
    for name, x in data.signals.items():
        rows.append({"signal": name, "min": float(np.min(x)) if x.size else None,
                     "max": float(np.max(x)) if x.size else None, "rms": analysis.rms(x), "samples": int(x.size)})
    return rows, data


def review(path, as_json: bool = False, signals=None, j1_signal: str = "body.top.z.a") -> str:
    """Channels, per-signal min, max and RMS of a log, and J1 when the body acceleration is there."""
    rows, data = stats_table(path, signals)
    t = data.time
    metrics = {}
    if j1_signal in data.signals:
        metrics["J1"] = {"value": analysis.j1(data[j1_signal]), "unit": "m/s2", "signal": j1_signal}
    head = {"log": str(path), "complete": data.complete, "messages": int(t.size),
            "t_start": float(t[0]) if t.size else None, "t_end": float(t[-1]) if t.size else None,
            "channels": ["/cosim"], "metrics": metrics, "signals": rows}
    if as_json:
        return json.dumps(head, indent=2)
    lines = [f"{path}: channel /cosim, {t.size} messages, t = {head['t_start']}–{head['t_end']} s"
             + ("" if data.complete else " (incomplete log: read up to its last whole chunk)")]
    if "J1" in metrics:
        lines.append(f"J1 (RMS body vertical acceleration, {j1_signal}): {metrics['J1']['value']:.6g} m/s²")
    lines.append(f"{'signal':34s} {'min':>12s} {'max':>12s} {'rms':>12s}")
    for r in rows:
        lines.append(f"{r['signal']:34s} {r['min']:12.5g} {r['max']:12.5g} {r['rms']:12.5g}")
    return "\n".join(lines)


def modes(path, signals, start=None, as_json: bool = False, levels: int = 4) -> str:
    """Modal frequencies and damping ratios identified from the logged response (ERA)."""
    data = read(path, signals=signals)
    if not data.signals:
        raise CosimError(f"{path}: no signal matches {' '.join(signals)}")
    keep = data.time >= (start if start is not None else data.time[0])
    t = data.time[keep]
    Y = np.column_stack([x[keep] for x in data.signals.values()])
    found = analysis.identify_modes(t, Y, levels=levels)
    z_min = min((m["damping_ratio"] for m in found), default=None)
    if as_json:
        return json.dumps({"log": str(path), "signals": list(data.signals), "modes": found,
                           "min_damping_ratio": z_min}, indent=2)
    lines = [f"{path}: modes from {', '.join(data.signals)} ({t[0]:g}–{t[-1]:g} s)",
             f"{'frequency [Hz]':>15s} {'damping ratio':>14s}"]
    lines += [f"{m['frequency_hz']:15.4f} {m['damping_ratio']:14.5f}" for m in found]
    lines.append(f"minimum damping ratio: {z_min:.5f}" if z_min is not None else "no oscillatory mode found")
    return "\n".join(lines)


def export_csv(path, csv_path, signals=None, t_range=None) -> int:
    """Write ``time`` and one column per signal (named ``<instance>.<variable>``)."""
    data = read(path, signals=signals, t_range=t_range)
    if signals and not data.signals:
        raise CosimError(f"{path}: no signal matches {' '.join(signals)}")
    names = list(data.signals)
    arr = np.column_stack([data.time] + [data.signals[n] for n in names])
    Path(csv_path).parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(csv_path, arr, delimiter=",", header=",".join(["time"] + names), comments="", fmt="%.10g")
    return int(arr.shape[0])


# the 001 paper's Table 2 (step input), RMS sprung-mass acceleration [m/s²]
PAPER_RMS = {"quarter_car_passive": 2.0046, "quarter_car_parallel_inerter": 1.9640, "quarter_car_skyhook": 1.7176}
# (label, orchestration, --set overrides, label of the run it is compared with)
FLAGSHIP = [
    ("001 passive (S1)", "quarter_car_passive", [], "001 passive (S1)"),
    ("001 parallel inerter b=6 kg", "quarter_car_parallel_inerter", [], "001 passive (S1)"),
    ("001 two-state skyhook", "quarter_car_skyhook", [], "001 passive (S1)"),
    ("004 conventional (k2 || c)", "quarter_car_series_inerter", ["strut.network=S1"], "004 conventional (k2 || c)"),
    ("004 inerter in series", "quarter_car_series_inerter", [], "004 conventional (k2 || c)"),
]


def flagship(out: Path, folder: Path) -> str:
    """Run the quarter-car orchestrations of the 001 and 004 papers and tabulate ride and road holding."""
    from cosim.run import simulate

    rows, rms_of = [], {}
    for label, name, sets, _ in FLAGSHIP:
        stem = name + ("_" + "_".join(x.split("=")[1] for x in sets) if sets else "")
        res = simulate(folder / f"{name}.json", output=out / f"{stem}.mcap", sets=sets)
        d = read(res.log_path)
        rms_of[label] = analysis.rms(d["body.top.z.a"])
        rows.append((label, rms_of[label], analysis.peak(d["strut.deflection"]), analysis.rms(d["tyre.load"]),
                     PAPER_RMS.get(name) if not sets else None, res.log_path, res.stats))
    lines = ["Quarter cars on a 0.1 m road step, 5 s, h = 1 ms, Gauss-Seidel with extrapolation order 2", "",
             f"{'run':30s} {'RMS body acc':>13s} {'change':>8s} {'paper 001':>10s} "
             f"{'peak defl.':>11s} {'RMS tyre load':>14s} {'µs/step':>8s}",
             f"{'':30s} {'[m/s²]':>13s} {'[%]':>8s} {'[m/s²]':>10s} {'[m]':>11s} {'[N]':>14s}"]
    for (label, a, dfl, tl, paper, _, st), (_, _, _, base) in zip(rows, FLAGSHIP):
        chg = 100 * (a - rms_of[base]) / rms_of[base]
        lines.append(f"{label:30s} {a:13.4f} {chg:+8.2f} {format(paper, '.4f') if paper else '–':>10} {dfl:11.4f} "
                     f"{tl:14.1f} {st.us_per_step:8.1f}")
    lines += ["", "change: against the first run of the same paper; paper 001: its Table 2 (step input).",
              "004 prints no damper or inertance: c = 4000 N·s/m, b = 100 kg (orchestration description).",
              "logs: " + ", ".join(str(r[5]) for r in rows)]
    return "\n".join(lines)


def compare(paths, signals=None, reference: int = 0):
    """Runs side by side, signal by signal, on a common time grid.

    Signals present in every log are compared; runs with different steps are aligned
    by linear interpolation onto the first run's times (restricted to the common time
    span).  Per signal and run: RMS, peak |x|, peak-to-peak, RMS of the difference to the
    reference run and the change of the RMS against it [%].  Returns (rows, names)."""
    import fnmatch

    logs = [read(p, signals=signals) for p in paths]
    common = [n for n in logs[0].signals if all(n in lg.signals for lg in logs[1:])]
    if signals:
        common = [n for n in common if any(fnmatch.fnmatchcase(n, pat) for pat in signals)]
    if not common:
        raise CosimError(f"no signal is in every log{' and matches ' + ' '.join(signals) if signals else ''}")
    t0 = max(lg.time[0] for lg in logs)
    t1 = min(lg.time[-1] for lg in logs)
    ref_t = logs[reference].time
    grid = ref_t[(ref_t >= t0 - 1e-12) & (ref_t <= t1 + 1e-12)]
    rows = []
    for name in common:
        series = [np.interp(grid, lg.time, lg[name]) for lg in logs]
        base = series[reference]
        base_rms = analysis.rms(base)
        for k, (p, x) in enumerate(zip(paths, series)):
            r = analysis.rms(x)
            rows.append({"signal": name, "run": str(p), "rms": r, "peak": analysis.peak(x),
                         "peak_to_peak": analysis.peak_to_peak(x), "rms_difference": analysis.rms(x - base),
                         "change_pct": (100.0 * (r - base_rms) / base_rms) if base_rms else float("nan")})
    return rows, common


def format_compare(rows, style: str = "table") -> str:
    cols = ["signal", "run", "rms", "peak", "peak_to_peak", "rms_difference", "change_pct"]
    if style == "json":
        return json.dumps(rows, indent=2)
    if style == "csv":
        import csv
        import io

        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
        return buf.getvalue().rstrip("\n")

    def cell(r, c):
        v = r[c]
        return v if isinstance(v, str) else f"{v:.6g}"

    if style == "markdown":
        lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
        lines += ["| " + " | ".join(cell(r, c) for c in cols) + " |" for r in rows]
        return "\n".join(lines)
    width = {c: max(len(c), *(len(cell(r, c)) for r in rows)) for c in cols}
    lines = ["  ".join(c.rjust(width[c]) if c not in ("signal", "run") else c.ljust(width[c]) for c in cols)]
    for r in rows:
        lines.append("  ".join(cell(r, c).rjust(width[c]) if c not in ("signal", "run") else cell(r, c).ljust(width[c])
                               for c in cols))
    return "\n".join(lines)
