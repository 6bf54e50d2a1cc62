"""``cosim report``: one self-contained HTML page over one or more runs (metadata, metric
tables, the runs side by side, time-series and PSD plots embedded as base64 PNG data URIs;
no external resource)."""
from __future__ import annotations

import base64
import html
import json
from pathlib import Path

from cosim.files import write_text
from cosim.review import logmetrics, plot
from cosim.logs import stream
from cosim.review.tables import compare
from cosim.errors import CosimError, shown as shown_text
from cosim.patterns import matches, near

# signals plotted when present (quarter car, one-wheel train); others with --signals
DEFAULT_PLOTS = ["body.top.z.a", "body.top.z.x", "strut.deflection", "strut.force", "tyre.load"]
# transmissibility plotted when both signals are in every log: (title, input, output)
TRANSMISSIBILITY = [("road → body", "tyre.road.z.x", "body.top.z.x"),
                    ("track → floor (lateral)", "rail1.irr.y", "body.floor1.y.a")]


def _table(header, rows) -> str:
    h = "<thead><tr>" + "".join(f"<th>{html.escape(str(c))}</th>" for c in header) + "</tr></thead>" if header else ""
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_fmt(c))}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table>{h}<tbody>{body}</tbody></table>"


def _fmt(v) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def _img(png: bytes, alt: str) -> str:
    return f'<figure><img alt="{html.escape(alt)}" src="data:image/png;base64,{base64.b64encode(png).decode()}">' \
           f"<figcaption>{html.escape(alt)}</figcaption></figure>"


def _meta_rows(label, d) -> list:
    cosim = d.metadata.get("cosim", {})

    def get(key):
        try:
            return json.loads(cosim.get(key, "null"))
        except ValueError:
            return cosim.get(key)

    alg, track, versions = (v if isinstance(v, dict) else {} for v in (get("algorithm"), get("track"),
                                                                       get("versions")))
    run = d.metadata.get("run", {})
    try:
        wall = f"{float(run['wall_time_s']):.3g} s"
    except (KeyError, TypeError, ValueError):
        wall = "–"
    t = d.time
    return [["run", label], ["description", cosim.get("description", "")],
            ["orchestration", cosim.get("orchestration", "")],
            ["algorithm", f"{alg.get('name', '')}, extrapolation {alg.get('extrapolation', '')}, "
                          f"h = {alg.get('step_size', '')} s" if alg else ""],
            ["track", f"{track.get('file', '')} at {track.get('speed', '')} m/s" if track else "–"],
            ["messages", f"{t.size}, t = {t[0]:g}–{t[-1]:g} s" if t.size else "0"],
            ["complete", "yes" if d.complete else f"no ({d.status.reason if d.status else 'truncated log'})"],
            ["wall time", wall],
            ["versions", ", ".join(f"{k} {v}" for k, v in versions.items())]]


def report(paths, out, signals=None, metric_specs=None, title: str | None = None) -> Path:
    """Write the HTML report of the logs ``paths`` to ``out``; ``signals`` (glob patterns) choose
    the plotted and compared signals (default: those of DEFAULT_PLOTS in every log);
    ``metric_specs``: see :mod:`cosim.review.logmetrics` (default: the metrics that apply)."""
    heads = [stream(p).keep for p in paths]  # names only: no message is read yet
    kept = [set(h) for h in heads[1:]]
    common = [n for n in heads[0] if all(n in k for k in kept)]
    shown = ([n for p in signals for n in common if matches(n, p)] if signals
             else [n for n in DEFAULT_PLOTS if n in common]) or common[:4]
    missing = [p for p in signals or () if not any(matches(n, p) for n in common)]
    if missing:
        raise CosimError(f"--signals {shown_text(missing[0])} matches no signal of every log"
                         + near(missing[0], common))
    shown = list(dict.fromkeys(shown))
    runs = plot.load_runs(paths, shown + logmetrics.needed_signals(metric_specs))
    parts = [f"<h1>{html.escape(title or 'cosim report: ' + ', '.join(r[0] for r in runs))}</h1>"]
    parts.append("<h2>Runs</h2>")
    for label, d, _ in runs:
        parts.append(f"<h3>{html.escape(label)}</h3>" + _table(None, _meta_rows(label, d)))
    rows = logmetrics.table([d for _, d, _ in runs], metric_specs, [u for _, _, u in runs])
    if rows:
        parts.append("<h2>Metrics</h2>")
        parts.append(_table(["metric", "signals", "run", "value", "unit", "change [%]"],
                            [[r["metric"], r["signals"], runs[r["run"]][0], r["value"], r["unit"],
                              r["change_pct"] if r["run"] else "–"] for r in rows]))
    if len(runs) > 1 and shown:
        cmp_rows, _ = compare(paths, signals=shown)
        parts.append("<h2>Side by side (aligned on the first run's times)</h2>")
        label_of = {str(p): lab for p, (lab, _, _) in zip(paths, runs)}
        parts.append(_table(["signal", "run", "RMS", "peak", "peak-to-peak", "RMS difference", "change [%]"],
                            [[r["signal"], label_of[r["run"]], r["rms"], r["peak"], r["peak_to_peak"],
                              r["rms_difference"], r["change_pct"]] for r in cmp_rows]))
    if shown:
        parts.append("<h2>Plots</h2>")
        parts.append(_img(plot.png_bytes(plot.figure(runs, shown, "time")), "time histories: " + ", ".join(shown)))
        parts.append(_img(plot.png_bytes(plot.figure(runs, shown, "psd")), "Welch PSD: " + ", ".join(shown)))
    for what, inp, out_sig in TRANSMISSIBILITY:
        if inp in common and out_sig in common:
            pair = plot.load_runs(paths, [inp, out_sig])
            if not all(plot.varies(d[inp]) for _, d, _ in pair):  # a step at the start: no spectrum
                parts.append(f"<p>No transmissibility {html.escape(what)}: {html.escape(inp)} is constant in "
                             f"a run (a step at its start has no content at any frequency).</p>")
                continue
            parts.append(_img(plot.png_bytes(plot.figure(pair, [inp, out_sig], "frf")),
                              f"transmissibility {what}: {out_sig} / {inp} (H1, magnitude, phase, coherence)"))
    style = ("body{font-family:sans-serif;margin:2em;max-width:70em}table{border-collapse:collapse;margin:0.5em 0}"
             "td,th{border:1px solid #bbb;padding:2px 8px;text-align:left}th{background:#eee}"
             "img{max-width:100%}figure{margin:1em 0}")
    page = (f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>cosim report</title>"
            f"<style>{style}</style></head><body>{''.join(parts)}</body></html>")
    return write_text(out, page, [(p, f"the log {p} read by this report") for p in paths], "report")
