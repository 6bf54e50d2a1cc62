"""Metrics of logged runs: metric specs (``NAME:SIGNAL[,SIGNAL…][@key=value,…]``), the default
set for a log, and the side-by-side table over several runs.  The numbers come from
:mod:`cosim.review.metrics`; this module only finds the signals, the sample rate and the units."""
from __future__ import annotations

import itertools
import json
import math
from dataclasses import dataclass

import numpy as np

from cosim.review import analysis, metrics
from cosim.errors import CosimError, shown

# name: (number of signals (None: any), unit ('=' the signal's own), description)
METRICS = {
    "rms": (1, "=", "RMS of the signal"),
    "peak": (1, "=", "peak |x|"),
    "j1": (1, "m/s2", "J1: RMS body vertical acceleration (000 paper)"),
    "iso2631_wk": (1, "m/s2", "ISO 2631-1 Wk-weighted RMS acceleration (vertical)"),
    "iso2631_wd": (1, "m/s2", "ISO 2631-1 Wd-weighted RMS acceleration (horizontal)"),
    "wb_rms": (1, "m/s2", "Wb-weighted RMS acceleration (EN 12299 vertical)"),
    "n_mv": (3, "", "EN 12299 mean comfort N_MV (x, y, z floor accelerations; '-' for one not logged)"),
    "sperling_wz": (1, "", "Sperling ride index Wz (@direction=vertical|lateral)"),
    "dynamic_tyre_load": (1, "N", "RMS tyre force about static (@static=N)"),
    "working_space_peak": (1, "m", "suspension working space: peak |relative displacement|"),
    "working_space_rms": (1, "m", "suspension working space: RMS relative displacement"),
    "settling_time": (1, "s", "settling time, 2 % of the maximum (002 paper)"),
    "h2_step": (1, "", "H2 norm from a step of @step=height to the signal's integral (002 J1 from body z.a)"),
    "sum_y": (None, "N", "peak wheelset ΣY, 2 m moving average (@axle_load=N, speed=m/s; default the track's)"),
    "sum_y_ratio": (None, "", "peak ΣY over the GM/TT0088 limit W/3 + 10 kN (@axle_load=N)"),
    "wear_number": (4, "N", "mean wear number Tγ = Tx·γx + Ty·γy (signals Tx, γx, Ty, γy)"),
}


@dataclass
class Spec:
    """One metric request: metric name, signals and keyword parameters."""

    text: str
    name: str
    signals: list[str]
    params: dict


def parse(text: str) -> Spec:
    """``iso2631_wk:body.top.z.a`` or ``sum_y:ws.left.y.F,ws.right.y.F@axle_load=96000``."""
    head, _, opts = text.partition("@")
    name, _, sigs = head.partition(":")
    name = name.strip()
    if name not in METRICS:
        raise CosimError(f"metric {text!r}: unknown metric {name!r}; expected one of {', '.join(METRICS)}")
    signals = [s.strip() for s in sigs.split(",") if s.strip()]
    want = METRICS[name][0]
    if not signals or (want is not None and len(signals) != want):
        raise CosimError(f"metric {text!r}: expected {want or 'one or more'} signal(s) after '{name}:'")
    params = {}
    allowed = PARAMS.get(name, {})
    for kv in filter(None, (p.strip() for p in opts.split(","))):
        k, eq, v = (x.strip() for x in kv.partition("="))
        if not eq:
            raise CosimError(f"metric {shown(text)}: parameter {shown(kv)} should be key=value")
        if k not in allowed:
            raise CosimError(f"metric {shown(text)}: {name} has no parameter {shown(k)}" +
                             (f"; its parameters are {', '.join('@' + a for a in allowed)}" if allowed else ""))
        kind = allowed[k]
        if isinstance(kind, tuple):
            if v not in kind:
                raise CosimError(f"metric {shown(text)}: @{k}: expected one of {', '.join(kind)}, got {shown(v)}")
            params[k] = v
            continue
        try:
            x = float(v)
        except ValueError:
            x = math.nan
        if not math.isfinite(x) or (kind == "positive" and x <= 0):
            raise CosimError(f"metric {shown(text)}: @{k}: expected a finite number"
                             f"{' > 0' if kind == 'positive' else ''}, got {shown(v)}")
        lo, hi = RANGES.get(k, (-math.inf, math.inf))
        if not lo <= x <= hi:
            raise CosimError(f"metric {shown(text)}: @{k}: expected from {lo:g} to {hi:g}, got {shown(v)}")
        params[k] = x
    return Spec(text, name, signals, params)


# the @key=value parameters each metric takes: "positive", "number" or the words it accepts
_LOAD = {"axle_load": "positive", "speed": "positive"}
PARAMS = {"n_mv": {"window": "positive"}, "sperling_wz": {"direction": ("vertical", "lateral")},
          "dynamic_tyre_load": {"static": "number"}, "settling_time": {"final": "number"},
          "h2_step": {"step": "positive"}, "sum_y": _LOAD, "sum_y_ratio": _LOAD}
RANGES = {"window": (0.1, 3600.0)}  # [s] EN 12299's N_MV windows are 5 s


DEFAULTS = [("j1", "body.top.z.a"), ("iso2631_wk", "body.top.z.a"), ("sperling_wz", "body.top.z.a"),
            ("working_space_peak", "strut.deflection"), ("working_space_rms", "strut.deflection"),
            ("dynamic_tyre_load", "tyre.load"), ("settling_time", "body.top.z.x")]


def default_specs(signals) -> list[Spec]:
    """The metrics that apply to a log's signals (the quarter car's and the one-wheel train's names)."""
    return [parse(f"{n}:{s}") for n, s in DEFAULTS if s in signals]


def needed_signals(specs_text=None) -> list[str]:
    """The signals the metric specs (or the default set) read, so a log is read for those only."""
    if specs_text:
        return sorted({s for t in specs_text for s in parse(t).signals if s != "-"})
    return sorted({s for _, s in DEFAULTS})


def evaluate(spec: Spec, data, units: dict | None = None) -> dict:
    """Value of one metric on a :class:`cosim.logs.LogData`: {metric, signals, value, unit}."""
    t = data.time
    if t.size < 2:
        raise CosimError(f"metric {spec.text!r}: the log has fewer than two samples")
    arrays = []
    for s in spec.signals:
        if s == "-" and spec.name == "n_mv":
            arrays.append(np.zeros_like(t))
        elif s not in data:
            raise CosimError(f"metric {spec.text!r}: signal {s!r} is not in the log")
        else:
            arrays.append(data[s])
    tu, xs, dt = analysis.uniform(t, *arrays)  # for the filters and windows; a variable-step log resampled
    fs = 1.0 / dt
    p = spec.params
    try:
        with np.errstate(all="ignore"):  # a value that is not finite is said below, not warned of
            v = _value(spec, t, arrays, xs, dt, fs, p, data)
    except ValueError as e:
        raise CosimError(f"metric {spec.text!r}: {e}") from None
    if not np.isfinite(v) and all(np.all(np.isfinite(a)) for a in arrays):
        raise CosimError(f"metric {spec.text!r}: its value is {float(v)} though the signals are finite; check its "
                         f"parameters")
    unit = METRICS[spec.name][1]
    if unit == "=":
        unit = (units or {}).get(spec.signals[0], "")
    return {"metric": spec.name, "signals": ",".join(spec.signals), "value": float(v), "unit": unit,
            "spec": spec.text}


def _value(spec: Spec, t, arrays, xs, dt: float, fs: float, p: dict, data) -> float:
    """The metric's value: ``arrays`` the signals at the log's times ``t``, ``xs`` resampled every ``dt``."""
    n = spec.name
    if n in ("rms", "j1"):
        v = analysis.rms(arrays[0], t)  # over time: exact on a variable-step log
    elif n == "peak":
        v = analysis.peak(arrays[0])
    elif n in ("iso2631_wk", "iso2631_wd", "wb_rms"):
        v = metrics.weighted_rms(xs[0], fs, {"iso2631_wk": "Wk", "iso2631_wd": "Wd", "wb_rms": "Wb"}[n])
    elif n == "n_mv":
        v = metrics.n_mv(*xs, fs=fs, window=p.get("window", 5.0))
    elif n == "sperling_wz":
        v = metrics.sperling_wz(xs[0], fs, p.get("direction", "vertical"))
    elif n == "dynamic_tyre_load":
        v = analysis.rms(arrays[0] - p.get("static", 0.0), t)  # metrics.dynamic_tyre_load over time
    elif n == "working_space_peak":
        v = metrics.working_space(arrays[0])["peak"]
    elif n == "working_space_rms":
        v = analysis.rms(arrays[0], t)
    elif n == "settling_time":
        v = metrics.settling_time(t, arrays[0], p.get("final"))
    elif n == "h2_step":
        if "step" not in p:
            raise CosimError(f"metric {spec.text!r}: give the input step's height, e.g. @step=0.01 [m]")
        v = metrics.h2_norm_from_step(t, arrays[0], p["step"])  # a trapezoid over the log's own times
    elif n in ("sum_y", "sum_y_ratio"):
        if "axle_load" not in p:
            raise CosimError(f"metric {spec.text!r}: give the static axle load, e.g. @axle_load=96000 [N]")
        speed = p.get("speed") or _track_speed(data)
        if not speed:
            raise CosimError(f"metric {spec.text!r}: the log has no track speed; give @speed=m/s")
        r = metrics.sum_y(xs, dt, speed, p["axle_load"])
        v = r["peak"] if n == "sum_y" else r["ratio"]
    elif n == "wear_number":
        v = analysis.time_mean(metrics.wear_number(*arrays), t)
    else:  # pragma: no cover - METRICS and this switch list the same names
        raise CosimError(f"metric {spec.text!r} has no implementation")
    return v


def _track_speed(data) -> float | None:
    try:
        return float(json.loads(data.metadata.get("cosim", {}).get("track", "{}")).get("speed")) or None
    except (TypeError, ValueError):
        return None


MAX_TABLED = 10_000  # logs of one metric table (read one at a time: the rows are what grows)


def table(logs, specs_text=None, units: list[dict] | None = None) -> list[dict]:
    """Metrics side by side: one row per metric and run, with the change [%] against the first run.
    ``logs``: LogData objects, any iterable (each is evaluated and let go before the next is taken,
    so a generator of logs holds one at a time); ``specs_text``: metric specs (default
    :func:`default_specs` of the first log)."""
    # per spec: its rows, one per log so far (None for a default left out); a mistaken spec is
    # said before any log is read
    columns = [(parse(s), []) for s in specs_text] if specs_text else None
    for lg, u in zip(logs, units if units is not None else itertools.repeat(None)):
        if columns is None:
            columns = [(s, []) for s in default_specs(lg.signals)]
        for i, (spec, got) in enumerate(columns):
            if got is None:
                continue
            try:
                got.append(evaluate(spec, lg, u))
            except CosimError as e:
                if specs_text:  # asked for: an error; a default that does not apply to this log: said, left out
                    raise
                import warnings

                warnings.warn(f"default metric left out: {e}", stacklevel=2)
                columns[i] = (spec, None)
    rows = []
    for _, got in columns or ():
        if not got:
            continue
        base = got[0]["value"]
        for k, r in enumerate(got):
            r["run"] = k
            r["change_pct"] = 100.0 * (r["value"] - base) / base if base else float("nan")
            rows.append(r)
    return rows


def format_table(rows, style: str = "table") -> str:
    """Metric rows as a terminal table, CSV, Markdown or JSON."""
    cols = ["metric", "signals", "run", "value", "unit", "change_pct"]
    if style == "json":
        return json.dumps(rows, indent=2)

    def cell(r, c):
        v = r[c]
        if c == "change_pct" and isinstance(v, (int, float)):
            return f"{v:+.2f}"  # a change in % to a hundredth
        if c == "unit":
            from cosim.review.plot import pretty_unit

            return pretty_unit(str(v))
        return f"{v:.6g}" if isinstance(v, float) else str(v)

    if style == "csv":
        import csv
        import io

        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
        return buf.getvalue().rstrip("\n")
    if style == "markdown":
        return "\n".join(["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
                         + ["| " + " | ".join(cell(r, c) for c in cols) + " |" for r in rows])
    width = {c: max(len(c), *(len(cell(r, c)) for r in rows)) if rows else len(c) for c in cols}
    num = ("value", "change_pct")
    line = (lambda vals: "  ".join(v.rjust(width[c]) if c in num else v.ljust(width[c]) for c, v in zip(cols, vals)))
    return "\n".join([line(cols)] + [line([cell(r, c) for c in cols]) for r in rows])
