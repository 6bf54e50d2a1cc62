"""Review of logs: per-signal statistics, modal identification, the streamed side-by-side comparison."""
from __future__ import annotations

import json
import math

import numpy as np

from cosim.review import analysis
from cosim.errors import CosimError, shown
from cosim.logs import read, stream, time_span
from cosim.logs.reader import check_count
from cosim.patterns import matches, near


def stats_table(path, signals=None) -> list[dict]:
    """min, max, RMS and samples of each signal matching ``signals`` (each pattern must match one)."""
    if signals:
        names = stream(path, signals=signals, warn=False).names
        for p in signals:
            if not any(matches(s, p) for s in names):
                raise CosimError(f"{path}: --signals {shown(p)} matches no signal of the log" + near(p, names))
    data = read(path, signals=signals)
    rows = []
    for name, x in data.signals.items():
        rows.append({"signal": name, "min": float(np.min(x)) if x.size else None,
                     "max": float(np.max(x)) if x.size else None, "rms": analysis.rms(x, data.time),
                     "samples": int(x.size)})
    return rows, data


def review(path, as_json: bool = False, signals=None, j1_signal: str | None = None) -> str:
    """Channels, per-signal min, max and RMS of a log, and J1 when the body acceleration is there
    (``j1_signal``, default body.top.z.a; one given that the log lacks is an error)."""
    rows, data = stats_table(path, signals)
    t = data.time
    metrics = {}
    if j1_signal is not None and j1_signal not in data.signals:
        accels = [n for n in data.signals if n.endswith(".a")][:6]
        where = "is not among the --signals read" if signals else f"is not a signal of {path}"
        raise CosimError(f"--j1 {shown(j1_signal)}: {where}" +
                         (f"; its accelerations include {', '.join(accels)}" if accels else ""))
    j1_signal = j1_signal or "body.top.z.a"
    if j1_signal in data.signals:
        metrics["J1"] = {"value": analysis.rms(data[j1_signal], t), "unit": "m/s2", "signal": j1_signal}
    status = data.status
    head = {"log": str(path), "complete": data.complete, "status": status.reason if status else "",
            "last_time": status.last_time if status else None, "messages": int(t.size),
            "t_start": float(t[0]) if t.size else None, "t_end": float(t[-1]) if t.size else None,
            "channels": ["/cosim"], "metrics": metrics, "signals": rows}
    if as_json:
        return json.dumps(head, indent=2)
    span = f"t = {head['t_start']}–{head['t_end']} s" if t.size else "no messages"
    lines = [f"{path}: channel /cosim, {t.size} messages, {span}"
             + ("" if data.complete else f" (incomplete: {head['status']})")]
    if "J1" in metrics:
        lines.append(f"J1 (RMS body vertical acceleration, {j1_signal}): {metrics['J1']['value']:.6g} m/s²")
    lines.append(f"{'signal':34s} {'min':>12s} {'max':>12s} {'rms':>12s}")
    for r in rows:
        lines.append(f"{r['signal']:34s} {_num(r['min'])} {_num(r['max'])} {_num(r['rms'])}")
    return "\n".join(lines)


def _num(v) -> str:
    """A table cell: the number, or a dash for a signal without samples."""
    return f"{v:12.5g}" if v is not None and np.isfinite(v) else f"{'–':>12s}"


MAX_COMPARED = 256  # logs of one comparison, streamed together (each holds a chunk, ~2 MB at most)
MAX_MODE_SIGNALS = 50  # signals of one realisation (its Hankel matrix has 200 rows per signal)
MIN_MODE_POINTS = 20  # logged points the identification of modes needs


def modes(path, signals, start=None, as_json: bool = False, levels: int = 4) -> str:
    """Modal frequencies and damping ratios identified from the logged response (ERA)."""
    data = read(path, signals=signals)
    if not data.signals:
        raise CosimError(f"{path}: no signal matches {' '.join(signals)}")
    if len(data.signals) > MAX_MODE_SIGNALS:
        raise CosimError(f"--signals: {len(data.signals)} signals match; modes are identified from at most "
                         f"{MAX_MODE_SIGNALS} (the realisation's matrices grow with their number)")
    keep = data.time >= (start if start is not None else data.time[0])
    t = data.time[keep]
    if t.size < MIN_MODE_POINTS:
        where = f"--start {start:g}" if start is not None else str(path)
        raise CosimError(f"{where}: {t.size} logged points from there; the log spans "
                         f"{data.time[0]:g}–{data.time[-1]:g} s and modes need at least {MIN_MODE_POINTS}")
    moving = {n: x[keep] for n, x in data.signals.items() if np.all(np.isfinite(x[keep])) and np.ptp(x[keep]) > 0}
    if not moving:
        raise CosimError(f"{path}: {', '.join(data.signals)} do not move from {t[0]:g} s on (constant or not "
                         f"finite); modes need a signal that responds")
    Y = np.column_stack(list(moving.values()))
    try:
        found = analysis.identify_modes(t, Y, levels=levels, tol=_realisation_tolerance(data, t))
    except (np.linalg.LinAlgError, ValueError) as e:
        raise CosimError(f"{path}: no modes could be identified from {', '.join(moving)}: {e}") from None
    z_min = min((m["damping_ratio"] for m in found), default=None)
    if as_json:
        return json.dumps({"log": str(path), "signals": list(data.signals), "modes": found,
                           "min_damping_ratio": z_min}, indent=2)
    lines = [f"{path}: modes from {', '.join(data.signals)} ({t[0]:g}–{t[-1]:g} s)",
             f"{'frequency [Hz]':>15s} {'damping ratio':>14s}"]
    lines += [f"{m['frequency_hz']:15.4f} {m['damping_ratio']:14.5f}" for m in found]
    lines.append(f"minimum damping ratio: {z_min:.5f}" if z_min is not None else "no oscillatory mode found")
    return "\n".join(lines)


def _realisation_tolerance(data, t) -> float:
    """ERA's singular-value cut for a log: 1e-6, or on the uneven points of a run by tolerance that
    tolerance (each signal is only that accurate, and the spline onto a uniform grid carries its
    error: below it, the realisation fits spurious modes; B1-B3 of the 000 paper showed ζ 0.0003-0.11
    for 0.21-0.32 at 1e-6)."""
    if analysis.is_uniform(t):
        return 1e-6
    try:
        tol = float(json.loads(data.metadata.get("run", {}).get("step_control", "null") or "null")["tolerance"])
    except (TypeError, KeyError, ValueError):
        return 1e-6
    return max(1e-6, tol) if math.isfinite(tol) else 1e-6


class _Aligned:
    """One log's signals, streamed, interpolated linearly at increasing query times."""

    def __init__(self, path, names, chunk_messages: int):
        self._chunks = iter(stream(path, signals=names, chunk_messages=chunk_messages))
        self.names = names
        self.t = np.zeros(0)
        self.x = {n: np.zeros(0) for n in names}
        self._done = False

    def at(self, tq: np.ndarray) -> dict[str, np.ndarray]:
        while not self._done and (self.t.size == 0 or self.t[-1] < tq[-1]):
            try:
                t, sig = next(self._chunks)
            except StopIteration:
                self._done = True
                break
            self.t = np.concatenate([self.t, t])
            for n in self.names:
                self.x[n] = np.concatenate([self.x[n], sig[n]])
        out = {n: np.interp(tq, self.t, self.x[n]) for n in self.names}
        k = max(int(np.searchsorted(self.t, tq[-1], side="right")) - 1, 0)  # keep the sample before the next query
        self.t = self.t[k:]
        for n in self.names:
            self.x[n] = self.x[n][k:]
        return out


def compare(paths, signals=None, reference: int = 0, chunk_messages: int = 65536):
    """Runs side by side, signal by signal, on a common time grid.

    Signals present in every log are compared; runs with different steps are aligned
    by linear interpolation onto the reference run's times (restricted to the common time
    span).  Per signal and run: RMS, peak |x|, peak-to-peak, RMS of the difference to the
    reference run and the change of the RMS against it [%].  The logs are streamed together
    in batches and only the compared signals are decoded, so memory does not grow with the
    logs' length (``chunk_messages`` per batch).  Returns (rows, names)."""
    check_count(paths, MAX_COMPARED, "compared together")
    chunk_messages = max(1024, chunk_messages // len(paths))  # the batches of all logs, not each, bounded
    heads = [stream(p, signals=signals) for p in paths]
    kept = [set(h.keep) for h in heads[1:]]
    common = [n for n in heads[0].keep if all(n in k for k in kept)]
    if not common:
        raise CosimError(f"no signal is in every log{' and matches ' + ' '.join(signals) if signals else ''}")
    spans = [time_span(p) for p in paths]
    if any(c == 0 for _, _, c in spans):
        empty = [str(p) for p, (_, _, c) in zip(paths, spans) if c == 0]
        raise CosimError(f"{', '.join(empty)}: the log has no message")
    t0 = max(s[0] for s in spans) - 1e-9
    t1 = min(s[1] for s in spans) + 1e-9
    cut = [f"{p} runs {a:g}–{b:g} s" for p, (a, b, _) in zip(paths, spans) if a < t0 - 1e-6 or b > t1 + 1e-6]
    if cut:
        import warnings

        warnings.warn(f"compared over the common time span {t0 + 1e-9:g}–{t1 - 1e-9:g} s only: {'; '.join(cut)}",
                      stacklevel=2)
    others = [_Aligned(p, common, chunk_messages) if k != reference else None for k, p in enumerate(paths)]
    acc = {(n, k): dict(n=0, s2=0.0, pk=0.0, lo=np.inf, hi=-np.inf, d2=0.0)
           for n in common for k in range(len(paths))}
    for t, ref in stream(paths[reference], signals=common, chunk_messages=chunk_messages):
        sel = (t >= t0) & (t <= t1)
        if not sel.any():
            continue
        tq = t[sel]
        series = [{n: ref[n][sel] for n in common} if o is None else o.at(tq) for o in others]
        for n in common:
            base = series[reference][n]
            for k, ser in enumerate(series):
                x, a = ser[n], acc[(n, k)]
                a["n"] += x.size
                a["s2"] += float(np.dot(x, x))
                a["pk"] = max(a["pk"], float(np.max(np.abs(x))))
                a["lo"], a["hi"] = min(a["lo"], float(x.min())), max(a["hi"], float(x.max()))
                d = x - base
                a["d2"] += float(np.dot(d, d))
    if acc[(common[0], reference)]["n"] == 0:
        raise CosimError(f"the logs share no time span ({', '.join(map(str, paths))})")
    rows = []
    for n in common:
        base_rms = np.sqrt(acc[(n, reference)]["s2"] / acc[(n, reference)]["n"])
        for k, p in enumerate(paths):
            a = acc[(n, k)]
            r = float(np.sqrt(a["s2"] / a["n"]))
            rows.append({"signal": n, "run": str(p), "rms": r, "peak": a["pk"], "peak_to_peak": a["hi"] - a["lo"],
                         "rms_difference": float(np.sqrt(a["d2"] / a["n"])),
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
        if isinstance(v, str):
            return v
        return f"{v:+.2f}" if c == "change_pct" else f"{v:.6g}"  # a change in % to a hundredth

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
