"""Every run option, defined once: its name, flag, type, unit, help and where an orchestration keeps it.

The command line's flags (``cosim run``, ``export-ssp``, ``critical-speed``, ``vehicle``, ``track``)
are made from these definitions (:func:`add_arguments`), :class:`cosim.run.RunOptions` has one
field per option, ``cosim.orchestration.load`` takes the overrides as keywords of the same names
and checks each once with :meth:`Option.check`, and a study file's values at an option's JSON
path (``stop_time``, ``track.speed`` …) are checked the same way.  A library error names the
option as its keyword (``speed=-3.0: expected …``); the command line names its flag instead
(``--speed -3.0: expected …``): an :class:`OptionError` knows both.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from cosim.errors import CosimError, shown


@dataclass(frozen=True)
class Option:
    """One run option.  ``kind``: number (finite, above ``minimum``), integer (one of ``choices``),
    text, assignment (``NAME=VALUE``, repeatable), path or switch."""

    name: str  # the keyword of RunOptions, simulate() and orchestration.load()
    flag: str  # the command line's
    kind: str
    help: str
    unit: str = ""  # of a number [SI]
    json: str | None = None  # where an orchestration keeps it ("*" for any name)
    metavar: str | None = None
    minimum: float | None = None  # a number must be above it
    choices: tuple = ()

    @property
    def repeated(self) -> bool:
        return self.kind == "assignment"

    def expected(self) -> str:
        """What a value must be, as the end of "expected …"."""
        if self.kind == "number":
            above = f" > {self.minimum:g}" if self.minimum is not None else ""
            return f"a finite number{above}" + (f" [{self.unit}]" if self.unit else "")
        if self.choices:
            return f"one of {', '.join(map(str, self.choices))}"
        if self.kind == "assignment":
            return self.metavar or "NAME=VALUE"
        return "a text" if self.kind in ("text", "path") else "true or false"

    def parse(self, text: str):
        """The value of the flag's text (the command line), checked."""
        if self.kind == "number":
            try:
                return self.check(float(text))
            except ValueError:
                raise OptionError(self, text, f"expected {self.expected()}") from None
        if self.kind == "integer":
            try:
                return self.check(int(text))
            except ValueError:
                raise OptionError(self, text, f"expected {self.expected()}") from None
        return self.check(text)

    def check(self, value, where: str | None = None):
        """``value`` if it is one this option takes; else an :class:`OptionError` (``where`` None: the
        value came as the option) or a :class:`CosimError` starting with ``where`` (a file's JSON)."""
        problem = self._problem(value)
        if problem is None:
            return value
        if where is None:
            raise OptionError(self, value, f"expected {problem}")
        raise CosimError(f"{where}: expected {problem}, got {value!r}")

    def _problem(self, value) -> str | None:
        if self.kind == "number":
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) \
                and (self.minimum is None or value > self.minimum)
            return None if ok else self.expected()
        if self.kind == "integer":  # a whole-number float is an integer, as in JSON Schema (a grid's 1.0)
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and float(value).is_integer() \
                and (not self.choices or value in self.choices)
            return None if ok else self.expected()
        if self.kind == "assignment":
            name, eq, _ = value.partition("=") if isinstance(value, str) else ("", "", "")
            needs_dot = self.metavar is not None and self.metavar.startswith("INSTANCE.")
            return None if eq and name and ("." in name or not needs_dot) else self.expected()
        if self.kind in ("text", "path"):
            return None if isinstance(value, str) and value else self.expected()
        return None


    def schema(self) -> dict:
        """What the orchestration's JSON Schema says of the option's value at :attr:`json`."""
        out = {"type": {"number": "number", "integer": "integer"}.get(self.kind, "string")}
        if self.minimum is not None:
            out["exclusiveMinimum"] = self.minimum
        if self.choices:
            out["enum"] = list(self.choices)
        return out


class OptionError(CosimError):
    """A run option's value it does not take: said with the option's keyword (a Python caller) or,
    by :meth:`as_flag`, with its command-line flag."""

    def __init__(self, option: Option, value, problem: str):
        self.option, self.value, self.problem = option, value, problem
        super().__init__(f"{option.name}={value!r}: {problem}")

    def as_flag(self) -> str:
        """The message as the command line says it: the flag (``-o`` for the output) and the value given."""
        if self.option.kind == "switch":
            return f"{self.option.flag}: {self.problem}"
        flag = "-o" if self.option is OUTPUT else self.option.flag
        value = self.value if isinstance(self.value, (int, float)) else shown(self.value)
        return f"{flag} {value}: {self.problem}"


SETS = Option("sets", "--set", "assignment", "override a parameter (instance globs allowed: rail*.lambda=0.2)",
              json="instances.*.parameters", metavar="INSTANCE.PARAM=VALUE")
SOURCES = Option("sources", "--source", "assignment", "set a time source's value (0 switches it off)",
                 json="sources.*.value", metavar="NAME=VALUE")
STOP_TIME = Option("stop_time", "--stop-time", "number", "end of the run", unit="s", json="stop_time", minimum=0.0)
STEP_SIZE = Option("step_size", "--step-size", "number", "communication step", unit="s", json="step_size",
                   minimum=0.0)
TOLERANCE = Option("tolerance", "--tolerance", "number", "run by tolerance: the step controller keeps each step's "
                   "estimated coupling error within this fraction of each signal's scale (default 1e-3 with "
                   "a step object; --step-size is then the first step)", json="step.tolerance", minimum=0.0)
MAX_STEP = Option("max_step", "--max-step", "number", "the largest step of a run by tolerance", unit="s",
                  json="step.max", minimum=0.0)
LOG_INTERVAL = Option("log_interval", "--log-interval", "number", "log a point every this many seconds (fixed steps: "
                      "a whole number of steps; by tolerance: the steps end on each)", unit="s",
                      json="log.interval", minimum=0.0)
ALGORITHM = Option("algorithm", "--algorithm", "text", "co-simulation algorithm: auto, jacobi, gauss-seidel, "
                   "implicit or a registered one", json="algorithm.name")
EXTRAPOLATION = Option("extrapolation", "--extrapolation", "integer", "input extrapolation order",
                       json="algorithm.extrapolation", choices=(0, 1, 2))
SPEED = Option("speed", "--speed", "number", "forward speed", unit="m/s", json="track.speed", minimum=0.0)
OUTPUT = Option("output", "--output", "path", "the MCAP log file")
LOG = Option("log", "--no-log", "switch", "do not write a log (benchmarks)")
EPOCH = Option("epoch", "--epoch", "number", "the log's time zero: ISO 8601 (2026-01-01T08:00:00Z) or "
               "seconds since 1970; Foxglove shows it as the date", unit="s since 1970", metavar="TIME")
LIVE = Option("live", "--live", "switch", "serve the run to Foxglove over its WebSocket protocol while it is "
              "logged (decimated to 50 messages/s; the log keeps every step)")

RUN = (SETS, SOURCES, STOP_TIME, STEP_SIZE, TOLERANCE, MAX_STEP, LOG_INTERVAL, ALGORITHM, EXTRAPOLATION, SPEED, OUTPUT,
       LOG, EPOCH, LIVE)
OVERRIDES = (SETS, STOP_TIME, STEP_SIZE, TOLERANCE, MAX_STEP, LOG_INTERVAL, ALGORITHM, EXTRAPOLATION, SOURCES, SPEED)  # what load() changes
BY_NAME = {o.name: o for o in RUN}
BY_JSON = {o.json: o for o in RUN if o.json and "*" not in o.json}


def add_arguments(parser, *names: str, default_note: dict[str, str] | None = None, **defaults) -> None:
    """Add the options ``names`` to an argparse parser, as defined here; ``default_note``: the end of an
    option's help saying what it defaults to in this command, ``defaults``: defaults of this command."""
    import argparse

    notes = default_note or {}
    for name in names:
        opt = BY_NAME[name]
        help_text = opt.help + (f" [{opt.unit}]" if opt.unit and opt.kind == "number" else "")
        if name in notes:
            help_text += f" (default: {notes[name]})"
        kw = dict(dest=opt.name, help=help_text)
        if opt.kind == "switch":
            kw["action"] = "store_false" if opt.flag.startswith("--no-") else "store_true"
        elif opt.repeated:
            kw.update(action="append", metavar=opt.metavar, type=_argparse_type(opt, argparse))
        else:
            kw["type"] = _epoch if opt is EPOCH else _argparse_type(opt, argparse)
            if opt.metavar:
                kw["metavar"] = opt.metavar
        if name in defaults:
            kw["default"] = defaults[name]
        flags = ("-o", opt.flag) if opt is OUTPUT else (opt.flag,)
        parser.add_argument(*flags, **kw)


def _argparse_type(opt: Option, argparse):
    def parse(text: str):
        try:
            return opt.parse(text)
        except OptionError as e:
            raise argparse.ArgumentTypeError(f"{e.problem}, got {text!r}") from None
    parse.__name__ = opt.kind
    return parse


def _epoch(text: str) -> float:
    """--epoch: seconds since 1970, or an ISO 8601 time (UTC unless it says otherwise)."""
    import argparse
    import datetime as dt

    try:
        v = float(text)
    except ValueError:
        try:
            when = dt.datetime.fromisoformat(text.replace("Z", "+00:00"))
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an ISO 8601 time such as 2026-01-01T08:00:00Z or "
                                             f"seconds since 1970, got {text!r}") from None
        if when.tzinfo is None:
            when = when.replace(tzinfo=dt.timezone.utc)
        v = when.timestamp()
    if not math.isfinite(v) or not 0 <= v < 1e10:  # log times are unsigned ns: 1970 to 2286
        raise argparse.ArgumentTypeError(f"expected a time from 1970 to 2286 in seconds since 1970 (not "
                                         f"milliseconds) or ISO 8601, got {text}")
    return v
