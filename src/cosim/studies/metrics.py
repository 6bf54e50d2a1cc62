"""Metric specs: a named function of :mod:`cosim.review.analysis` applied to logged signals.

A spec is a JSON object::

    {"name": "rms_body_acc", "fn": "rms", "signal": "body.top.z.a", "window": [1.0, null], "args": {}}

* ``fn``: any public function of :mod:`cosim.review.analysis`, looked up by name, so a function added
  there (ISO 2631, Sperling, ...) is usable at once.  A function whose first parameter is called
  ``t`` or ``time`` also gets the time vector [s] first; one with a keyword ``t`` (``rms``) gets it
  as that, so its mean is over time on the uneven log of a run by tolerance.
* ``signal``: one ``<instance>.<variable>`` or a list of them (passed positionally, in order).
* ``window``: optional ``[start, end]`` [s]; ``null`` leaves that side open.
* ``args``: optional keyword arguments of the function.

The result must be one number (it becomes a column of the batch summary).
"""
from __future__ import annotations

import hashlib
import inspect
import json

import numpy as np

from cosim.review import analysis
from cosim.errors import CosimError, shown
from cosim import schema

KEYS = {"name", "fn", "signal", "window", "args"}
MAX_COUNT_ARG = 100_000  # an integer argument of an analysis function (iterations, an order, samples)


def available() -> list[str]:
    """Names of the analysis functions a metric can use."""
    return sorted(n for n, f in vars(analysis).items()
                  if inspect.isfunction(f) and not n.startswith("_") and f.__module__ == analysis.__name__)


def check(spec, where: str) -> dict:
    """Validate one metric spec (``where`` names it, e.g. ``batch.json: metrics[0]``); return it."""
    if not isinstance(spec, dict):
        raise CosimError(f"{where}: expected an object {{\"name\", \"fn\", \"signal\"}}, got {spec!r}")
    extra = set(spec) - KEYS
    if extra:
        raise CosimError(schema.unknown_keys(where, extra, KEYS))
    for key in ("name", "fn", "signal"):
        if key not in spec:
            raise CosimError(f"{where}: missing {key!r}")
    if not isinstance(spec["name"], str) or not spec["name"]:
        raise CosimError(f"{where}.name: expected a non-empty string")
    if spec["fn"] not in available():
        raise CosimError(f"{where}.fn: unknown analysis function {spec['fn']!r}; "
                         f"available: {', '.join(available())}")
    sig = spec["signal"]
    if not (isinstance(sig, str) or (isinstance(sig, list) and sig and all(isinstance(s, str) for s in sig))):
        raise CosimError(f"{where}.signal: expected a signal name or a list of them, got {sig!r}")
    win = spec.get("window")
    if win is not None and not (isinstance(win, list) and len(win) == 2
                                and all(w is None or isinstance(w, (int, float)) for w in win)):
        raise CosimError(f"{where}.window: expected [start, end] in s (null for open), got {win!r}")
    if win is not None and None not in win and not win[0] < win[1]:
        raise CosimError(f"{where}.window: the start {win[0]:g} s must come before the end {win[1]:g} s")
    if not isinstance(spec.get("args", {}), dict):
        raise CosimError(f"{where}.args: expected an object of keyword arguments")
    params = inspect.signature(getattr(analysis, spec["fn"])).parameters
    takes = [n for n, q in params.items() if q.kind in (q.POSITIONAL_OR_KEYWORD, q.KEYWORD_ONLY)]
    if not any(q.kind == q.VAR_KEYWORD for q in params.values()):
        for k in spec.get("args", {}):
            if k not in takes:
                raise CosimError(f"{where}.args: {spec['fn']} takes no argument {shown(k)}; it takes "
                                 f"{', '.join(takes)}")
    for k, v in spec.get("args", {}).items():  # counts (iterations, orders, samples) are bounded
        if isinstance(v, int) and not isinstance(v, bool) and abs(v) > MAX_COUNT_ARG:
            raise CosimError(f"{where}.args.{k}: expected an integer of at most {MAX_COUNT_ARG}, got {v}")
    return spec


def signals(spec: dict) -> list[str]:
    """The signals a spec reads."""
    return [spec["signal"]] if isinstance(spec["signal"], str) else list(spec["signal"])


def key(specs) -> str:
    """Hash of a list of specs (a finished run's metrics are recomputed when it changes)."""
    return hashlib.sha256(json.dumps(specs, sort_keys=True).encode()).hexdigest()[:16]


def evaluate(spec: dict, log) -> float:
    """Value of ``spec`` on a log read back with :func:`cosim.logs.read`."""
    t = np.asarray(log.time, dtype=float)
    keep = np.ones(len(t), dtype=bool)
    lo, hi = (spec.get("window") or [None, None])
    if lo is not None:
        keep &= t >= lo
    if hi is not None:
        keep &= t <= hi
    if keep.sum() < 2:
        span = f"{'start' if lo is None else lo}–{'end' if hi is None else hi} s"
        raise CosimError(f"metric {spec['name']!r}: window {span} holds {int(keep.sum())} logged point(s) of the "
                         f"run's {t[0]:g}–{t[-1]:g} s" if t.size else f"metric {spec['name']!r}: the log is empty")
    arrays = []
    for s in signals(spec):
        if s not in log:
            raise CosimError(f"metric {spec['name']!r}: signal {s!r} is not in the log; "
                             f"logged signals are {', '.join(log.keys())}")
        arrays.append(np.asarray(log[s], dtype=float)[keep])
    fn = getattr(analysis, spec["fn"])
    params = list(inspect.signature(fn).parameters)
    kwargs = dict(spec.get("args", {}))
    if params and params[0] in ("t", "time"):
        arrays.insert(0, t[keep])
    elif "t" in params:  # a mean over time (rms …): the log's own times, uneven in a run by tolerance
        kwargs.setdefault("t", t[keep])
    value = fn(*arrays, **kwargs)
    try:
        return float(value)
    except (TypeError, ValueError):
        raise CosimError(f"metric {spec['name']!r}: {spec['fn']} returned {type(value).__name__}, "
                         f"expected one number") from None
