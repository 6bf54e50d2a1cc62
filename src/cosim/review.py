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


def review(path, as_json: bool = False, signals=None) -> str:
    """Channels and per-signal min, max and RMS of a log."""
    rows, data = stats_table(path, signals)
    t = data.time
    head = {"log": str(path), "complete": data.complete, "messages": int(t.size),
            "t_start": float(t[0]) if t.size else None, "t_end": float(t[-1]) if t.size else None,
            "channels": ["/cosim"], "signals": rows}
    if as_json:
        return json.dumps(head, indent=2)
    lines = [f"{path}: channel /cosim, {t.size} messages, t = {head['t_start']}–{head['t_end']} s"
             + ("" if data.complete else " (incomplete log: read up to its last whole chunk)")]
    lines.append(f"{'signal':34s} {'min':>12s} {'max':>12s} {'rms':>12s}")
    for r in rows:
        lines.append(f"{r['signal']:34s} {r['min']:12.5g} {r['max']:12.5g} {r['rms']:12.5g}")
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
FLAGSHIP = ["quarter_car_passive", "quarter_car_parallel_inerter", "quarter_car_skyhook",
            "quarter_car_series_inerter"]


def flagship(out: Path, folder: Path) -> str:
    """Run the four quarter-car orchestrations and tabulate ride and road-holding metrics."""
    from cosim.run import simulate

    rows = []
    for name in FLAGSHIP:
        res = simulate(folder / f"{name}.json", output=out / f"{name}.mcap")
        d = read(res.log_path)
        rows.append((name, analysis.rms(d["body.top.z.a"]), analysis.peak(d["strut.deflection"]),
                     analysis.rms(d["tyre.load"]), PAPER_RMS.get(name), res.log_path, res.stats))
    base = rows[0][1]
    lines = ["Quarter cars, 0.1 m road step, 5 s, h = 1 ms (Gauss-Seidel, extrapolation order 2)", "",
             f"{'run':30s} {'RMS body acc':>13s} {'vs passive':>10s} {'paper 001':>10s} "
             f"{'peak defl.':>11s} {'RMS tyre load':>14s} {'µs/step':>8s}",
             f"{'':30s} {'[m/s²]':>13s} {'[%]':>10s} {'[m/s²]':>10s} {'[m]':>11s} {'[N]':>14s}"]
    for name, a, dfl, tl, paper, _, st in rows:
        chg = 100 * (a - base) / base
        lines.append(f"{name:30s} {a:13.4f} {chg:+10.2f} {paper if paper else '–':>10} {dfl:11.4f} "
                     f"{tl:14.1f} {st.us_per_step:8.1f}")
    lines += ["", "The series-inerter car (004) has other masses and stiffnesses; its % is against the 001 "
              "passive car only for scale.", "logs: " + ", ".join(str(r[5]) for r in rows)]
    return "\n".join(lines)
