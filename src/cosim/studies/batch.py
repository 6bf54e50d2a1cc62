"""``cosim batch BATCH.json``: a base orchestration, its variations, the metrics of every run.

BATCH.json (paths relative to the file)::

    {"description": "what the batch shows",
     "orchestration": "quarter_car_parallel_inerter.json",
     "set":   {"strut.network": "S2", "stop_time": 5},          # applied to every run
     "cases": [{"name": "S1", "set": {"strut.b": 0}}, ...],     # a list of cases (each a set of values,
                                                                 # optionally its own "orchestration" file
                                                                 # or "vehicle": {"kind": "train", "cars": 12,
                                                                 # "layout": "S2-T5"}, as cosim vehicle writes,
                                                                 # or its own road "track": {...}, null for
                                                                 # the orchestration's own track file)
     "grid":  {"strut.b": [0, 6, 20], "track.speed": {"from": 10, "to": 30, "num": 3}},
     "sample": {"method": "lhs" | "random", "n": 20, "seed": 1, "bounds": {"strut.c": [500, 3000]}},
     "seeds": [1, 2, 3],                                         # one ISO 8608 road per seed (see track)
     "track": {"kind": "iso8608", "class": "C"},                 # or "seed_parameter": "rig.seed"
     "metrics": [{"name": "rms_body_acc", "fn": "rms", "signal": "body.top.z.a", "window": [1, null]}],
     "log": "all" | "metrics",                                   # what each run's MCAP keeps
     "reference": "S1",                                          # a case: adds <metric>_rel columns
     "derived": {"pys": "2 * bogie1.b1**2 * p1l.k_x"},           # columns computed from parameters
     "critical_speed": {"min": 80, "max": 200, "points": 3, "stop_time": 3},  # see below
     "best": {"metric": "rms_body_acc", "over": "strut.b", "paper": {...}}}  # :mod:`cosim.studies.best`

The runs are the product cases × grid × sample × seeds (each factor optional); later factors
override earlier ones.  With ``reference`` (a case name) the summary also gives each metric
relative to the reference case's run at the same grid point, sample and seed (``<metric>_rel``).
``derived`` columns are arithmetic of each run's parameters (:mod:`cosim.studies.derived`).
A value's key is a ``--set`` path or an orchestration JSON path (see
:mod:`cosim.studies.runs`).  The output folder holds ``runs/<key>/`` per run (orchestration,
road, ``run.mcap``, ``result.json``) and ``summary.csv`` / ``summary.parquet`` built from the
result files.  A re-run skips runs whose result is ``ok`` (and only recomputes their metrics
from the log when the metric list changed); failed runs are run again.

With ``critical_speed`` (instead of ``metrics``) every run is a critical-speed search of its
orchestration (:func:`cosim.studies.critical_speed.search`; keys ``min``, ``max`` [m/s],
``points``, ``bracket`` (relative width), ``tolerance`` (trials by tolerance), ``stop_time`` [s],
``disturbance``, ``signals``, ``workers``: trial processes per run, default 1) and its metrics are the columns of :data:`CRITICAL_SPEED_COLUMNS`.
"""
from __future__ import annotations

import contextlib
import csv
import itertools
import json
import math
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim.errors import CosimError, RunInterrupted, shown
from cosim.files import writing, write_text
from cosim import schema
from cosim.studies import derived as _derived
from cosim.studies import metrics as _metrics
from cosim.studies import runs as study_runs
from cosim.studies.worker import RESULT, compute_metrics, row_of, write_json_durably

CRITICAL_SPEED_KEYS = {"min", "max", "points", "bracket", "tolerance", "stop_time", "disturbance", "signals", "workers"}
# a critical-speed run's metrics: V_cr [m/s] and [km/h] (NaN when not bracketed), V_cr or the end of the
# range it lies beyond (stable to max: max; unstable at min: min), the decay rates at the bracket's
# ends [1/s], the trials run and those that failed numerically
CRITICAL_SPEED_COLUMNS = ["v_cr", "v_cr_kmh", "v_cr_bound", "sigma_below", "sigma_above", "trials", "numerical_trials"]
NOT_RELATIVE = set(CRITICAL_SPEED_COLUMNS) - {"v_cr"}  # no <name>_rel column: only V_cr's ratio means something
FIXED_COLUMNS = ["index", "case", "seed"]
TAIL_COLUMNS = ["status", "error", "attempts", "wall_time_s", "run", "log"]


@dataclass
class BatchSpec:
    """A batch file read and checked: its runs, their metrics and what the summary tables need."""

    path: Path
    spec: dict
    base: object  # cosim.orchestration.Orchestration
    runs: list
    metrics: list[dict]
    log_signals: list[str] | None
    value_keys: list[str] = field(default_factory=list)
    reference: list | None = None  # per run: index of its reference run (same point, reference case)
    critical_speed: dict | None = None  # each run a critical-speed search with these settings
    best: dict | None = None  # the per-case best-value table (cosim.studies.best)

    @property
    def metrics_key(self) -> str:
        return _metrics.key(self.metrics)  # a critical-speed run's key adds its settings (run())

    @property
    def metric_names(self) -> list[str]:
        return CRITICAL_SPEED_COLUMNS if self.critical_speed else [m["name"] for m in self.metrics]


@dataclass
class BatchResult:
    rows: list[dict]
    out_dir: Path
    skipped: int
    failed: int
    wall_time: float
    reference: list | None = None
    best: str | None = None  # the "best" table as text

    @property
    def summary_csv(self) -> Path:
        return self.out_dir / "summary.csv"


MAX_RUNS = 1_000_000  # runs of one batch (counted before any is made)


def _count(n: float, where: str) -> None:
    """Refuse a batch dimension (or the whole batch) of more than MAX_RUNS runs, with the number."""
    if n > MAX_RUNS:
        raise CosimError(f"{where}: {n:.3g} runs is more than the {MAX_RUNS:.0e} a batch may have; split it "
                         f"or use a coarser grid")


MAX_BATCH_MEMORY = 1 << 30  # [bytes] the runs' configurations held while a batch is expanded


def _check_memory(n_runs: float, orchestration_bytes: int, n_keys: int, path) -> None:
    """Refuse a batch whose runs' configurations (each a copy of its orchestration, about 4 bytes in
    memory per byte of JSON, and its values) would not fit in MAX_BATCH_MEMORY."""
    need = n_runs * (4.0 * orchestration_bytes + 100.0 * n_keys)
    if need > MAX_BATCH_MEMORY:
        raise CosimError(f"{path}: {n_runs:.3g} runs of a {orchestration_bytes / 1e3:.0f} kB orchestration would "
                         f"hold about {need / 1e9:.2g} GB of run configurations, more than the "
                         f"{MAX_BATCH_MEMORY / 2**30:g} GiB a batch may; split it into several batches")


def _canonical(v):
    """``v`` with every number a float: 1000, 1000.0 and 1e3 set the same parameter value."""
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return float(v)
    if isinstance(v, list):
        return [_canonical(x) for x in v]
    if isinstance(v, dict):
        return {k: _canonical(x) for k, x in v.items()}
    return v


def _distinct(values: list, where: str) -> list:
    """An axis without repeats: the same run twice would race for one output folder."""
    seen = set()
    for v in values:
        key = json.dumps(_canonical(v), sort_keys=True)
        if key in seen:
            raise CosimError(f"{where}: the value {shown(v)} is given twice (1000 and 1e3 are one value); give "
                             f"each grid value once")
        seen.add(key)
    return values


def grid_values(spec, where: str) -> list:
    """A grid axis: a list of values or {"from", "to", "num"} / {"from", "to", "step"}."""
    if isinstance(spec, list):
        if not spec:
            raise CosimError(f"{where}: expected at least one value")
        return _distinct(spec, where)
    if isinstance(spec, dict) and {"from", "to"} <= set(spec) and set(spec) <= {"from", "to", "num", "step"}:
        try:
            a, b = float(spec["from"]), float(spec["to"])
            step = float(spec.get("step", 0.0))
        except (TypeError, ValueError):
            raise CosimError(f"{where}: \"from\", \"to\" and \"step\" must be numbers, got {spec!r}") from None
        if "num" in spec:
            num = spec["num"]
            if not isinstance(num, int) or isinstance(num, bool) or num < 1:
                raise CosimError(f"{where}.num: expected a whole number of values >= 1, got {num!r}")
            _count(num, f"{where}.num")
            if not np.isfinite([a, b]).all() or (num > 1 and a == b):
                raise CosimError(f"{where}: \"from\" and \"to\" must be finite and differ, got {a:g}, {b:g}")
            return [float(v) for v in np.linspace(a, b, num)]
        if "step" in spec and step > 0 and np.isfinite([a, b, step]).all():
            if b < a:
                raise CosimError(f"{where}: \"to\" {b:g} is below \"from\" {a:g}: the axis would be empty")
            n = np.floor((b - a) / step + 1e-9) + 1
            _count(n, where)
            n = int(n)
            return [float(a + i * step) for i in range(n)]
    raise CosimError(f"{where}: expected a list of values or {{\"from\", \"to\", \"num\" or \"step\" > 0}}, "
                     f"got {spec!r}")


def sample_values(spec, where: str) -> list[dict]:
    """Latin hypercube (scipy.stats.qmc) or uniform random samples inside bounds, seeded."""
    if not isinstance(spec, dict) or not isinstance(spec.get("bounds"), dict) or not spec["bounds"]:
        raise CosimError(f"{where}: expected {{\"method\": \"lhs\"|\"random\", \"n\", \"seed\", \"bounds\": "
                         f"{{key: [low, high]}}}}")
    method, n, seed = spec.get("method", "lhs"), spec.get("n"), int(spec.get("seed", 0))
    if method not in ("lhs", "random"):
        raise CosimError(f"{where}.method: {method!r} is not one of lhs, random")
    if isinstance(n, float) and n.is_integer():
        n = int(n)  # 1e3 in JSON
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise CosimError(f"{where}.n: expected a whole number of samples ≥ 1, got {shown(n)}")
    _count(n, f"{where}.n")
    keys = list(spec["bounds"])
    lo, hi = [], []
    for k in keys:
        b = spec["bounds"][k]
        if not (isinstance(b, list) and len(b) == 2 and all(isinstance(x, (int, float)) for x in b) and b[0] < b[1]):
            raise CosimError(f"{where}.bounds.{k}: expected [low, high] with low < high, got {b!r}")
        lo.append(float(b[0]))
        hi.append(float(b[1]))
    if method == "lhs":
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=len(keys), seed=seed).random(n)
    else:
        u = np.random.default_rng(seed).uniform(size=(n, len(keys)))
    x = np.asarray(lo) + u * (np.asarray(hi) - np.asarray(lo))
    return [{k: float(v) for k, v in zip(keys, row)} for row in x]


def load(path, extra: dict | None = None) -> BatchSpec:
    """Read and check BATCH.json; expand it into runs (the base orchestration is validated once).
    ``extra``: values set on every run besides the file's ``set`` (``cosim batch --tolerance``)."""
    path = Path(path)
    spec = study_runs.read_study(path, "batch")
    if extra:
        spec["set"] = {**spec.get("set", {}), **extra}
    study = _critical_speed_spec(spec, f"{path}")
    base = study_runs.load_base(path.parent / spec["orchestration"], f"{path}: orchestration")
    base_raw = study_runs.absolute_raw(base)

    common = spec.get("set", {})  # the file's shape is its schema's (cosim/schema/batch.schema.json)
    cases = spec.get("cases", [{"name": "", "set": {}}])
    case_list, bases, case_cs, case_track = [], {spec["orchestration"]: (base, base_raw)}, {}, {}
    named = [str(c.get("name", i)) for i, c in enumerate(cases)]
    for i, name in enumerate(named):
        if name in named[:i]:
            raise CosimError(f"{path}: cases[{i}].name: {shown(name)} is also the name of cases[{named.index(name)}]; "
                             f"give each case its own name")
    for i, c in enumerate(cases):
        key = json.dumps(c["vehicle"], sort_keys=True) if "vehicle" in c else c.get("orchestration", spec["orchestration"])
        if key not in bases:
            bases[key] = _case_base(path, c, i)
        case_list.append((str(c.get("name", i)), c.get("set", {}), *bases[key]))
        if "track" in c:  # the case's own road generator, or None: the orchestration's track file
            case_track[len(case_list) - 1] = study_runs.check_track_spec(c["track"], f"{path}: cases[{i}].track")
        if "critical_speed" in c:  # the case's own search settings over the batch's
            if study is None or not isinstance(c["critical_speed"], dict):
                raise CosimError(f"{path}: cases[{i}].critical_speed: expected an object of settings that "
                                 f"override the batch's \"critical_speed\" (which the batch must have)")
            case_cs[len(case_list) - 1] = check_critical_speed({**study, **c["critical_speed"]},
                                                               f"{path}: cases[{i}].critical_speed")
    grid = spec.get("grid", {})
    axes = {k: grid_values(v, f"{path}: grid.{k}") for k, v in grid.items()}
    n_grid = float(np.prod([float(len(v)) for v in axes.values()])) if axes else 1.0
    n_sample = spec["sample"].get("n", 1) if isinstance(spec.get("sample"), dict) else 1
    n_sample = float(n_sample) if isinstance(n_sample, (int, float)) and not isinstance(n_sample, bool) else 1.0
    n_seeds = len(spec.get("seeds", [None]))
    n_runs = len(cases) * n_grid * n_sample * n_seeds
    _count(n_runs, f"{path}: cases × grid × sample × seeds")
    sample_keys = list(spec["sample"].get("bounds") or {}) if isinstance(spec.get("sample"), dict) else []
    _check_memory(n_runs, max(len(json.dumps(raw)) for _, _, _, raw in case_list),
                  len(common) + len(axes) + len(sample_keys), path)
    seeds = _distinct(spec.get("seeds", [None]), f"{path}: seeds")
    seed_parameter = spec.get("seed_parameter")
    track_spec = study_runs.check_track_spec(spec.get("track"), f"{path}: track")
    if seeds != [None] and track_spec is None and not seed_parameter and not any(case_track.values()):
        raise CosimError(f"{path}: seeds: a seed needs a road generator (\"track\": {{\"kind\": \"iso8608\"}}) "
                         f"or a \"seed_parameter\" (e.g. \"rig.seed\")")

    shared = [*common, *axes, *sample_keys, *([seed_parameter] if seed_parameter else [])]
    keys = list(dict.fromkeys([*common, *(k for _, s, _, _ in case_list for k in s), *shared[len(common):]]))
    for name, cset, cbase, _ in case_list:  # every key against the orchestration it changes, before sampling
        for k in dict.fromkeys([*shared, *cset]):
            study_runs.check_key(k, cbase, f"{path}" + (f": case {name!r}" if cbase is not base else ""))
    grid_points = [dict(zip(axes, combo)) for combo in itertools.product(*axes.values())] if axes else [{}]
    samples = sample_values(spec["sample"], f"{path}: sample") if "sample" in spec else [{}]

    metric_specs = spec.get("metrics", [])
    for i, m in enumerate(metric_specs):
        _metrics.check(m, f"{path}: metrics[{i}]")
        for s in _metrics.signals(m):
            for cbase in {id(b): b for _, _, b, _ in case_list}.values():
                check_signal(s, cbase, f"{path}: metrics[{i}].signal")
    names = [m["name"] for m in metric_specs]
    if len(set(names)) != len(names):
        raise CosimError(f"{path}: metrics: names must be unique, got {names}")
    log_mode = spec.get("log", "all")
    log_signals = sorted({s for m in metric_specs for s in _metrics.signals(m)}) if log_mode == "metrics" else None

    runs = []
    run_base = []
    for (k, (case, cset, cbase, craw)), point, sample, seed in itertools.product(enumerate(case_list), grid_points,
                                                                               samples, seeds):
        values = {**common, **cset, **point, **sample}
        runs.append(study_runs.make_run(len(runs), case, values, seed, craw, case_track.get(k, track_spec),
                                  seed_parameter, str(path)))
        run_base.append(cbase)
        if study is not None:
            runs[-1].extra["critical_speed"] = case_cs.get(k, study)
    if not runs:
        raise CosimError(f"{path}: the batch has no runs (an empty grid, sample or case list)")
    vkeys = [k for k in keys if any(k in r.values for r in runs)]
    derived = spec.get("derived", {})
    for name, expr in derived.items():
        where = f"{path}: derived.{name}"
        if name in vkeys or name in FIXED_COLUMNS + TAIL_COLUMNS or name in {m["name"] for m in metric_specs}:
            raise CosimError(f"{where}: the name is already a column of the summary")
        tree = _derived.parse(expr, base, where)
        for r, rbase in zip(runs, run_base):
            r.extra.setdefault("derived", {})[name] = _derived.evaluate(tree, r.values, rbase, where)
    vkeys += list(derived)
    reference = None
    if "reference" in spec:
        names = [c[0] for c in case_list]
        if spec["reference"] not in names:
            raise CosimError(f"{path}: reference: {spec['reference']!r} is not a case; cases are {', '.join(names)}")
        group = len(runs) // len(case_list)
        ref = names.index(spec["reference"])
        reference = [ref * group + i % group for i in range(len(runs))]
    best = None
    if "best" in spec:
        from cosim.studies import best as _best

        if seeds != [None] or "sample" in spec:
            raise CosimError(f"{path}: best: a best value over a grid needs one run per grid point and case; "
                             f"leave out seeds and sample (or average them yourself from summary.csv)")
        best = _best.check(spec["best"], [m["name"] for m in metric_specs] if study is None
                           else CRITICAL_SPEED_COLUMNS, [k for k in vkeys if k not in derived],
                           [c[0] for c in case_list], f"{path}: best")
    _check_windows(metric_specs, runs, path)
    return BatchSpec(path, spec, base, runs, metric_specs, log_signals, vkeys, reference, study, best)


def _check_windows(specs: list[dict], runs: list, path: Path) -> None:
    """A metric window that starts at or after a run's stop time would be computed on nothing."""
    for i, m in enumerate(specs):
        lo = (m.get("window") or [None])[0]
        late = [r for r in runs if lo is not None and lo >= float(r.raw.get("stop_time", math.inf))]
        if late:
            raise CosimError(f"{path}: metrics[{i}].window: starts at {lo:g} s, at or after the stop time "
                             f"{float(late[0].raw['stop_time']):g} s of run {late[0].index}; the metric would "
                             f"have no point")


def _case_base(path: Path, case: dict, i: int):
    """(orchestration, raw JSON) of a case: its own file, or the vehicle ``cosim vehicle`` would write."""
    if "vehicle" not in case:
        b = study_runs.load_base(path.parent / str(case["orchestration"]), f"{path}: cases[{i}].orchestration")
        return b, study_runs.absolute_raw(b)
    import tempfile

    from cosim.vehicles import rail

    raw = rail.generate(case["vehicle"], f"{path}: cases[{i}].vehicle")
    with tempfile.TemporaryDirectory(prefix="cosim_vehicle_") as tmp:
        file = Path(tmp) / f"{case.get('name', i)}.json".replace("/", "_")
        file.write_text(json.dumps(raw))
        b = study_runs.load_base(file, f"{path}: cases[{i}].vehicle")
        return b, study_runs.absolute_raw(b)


def _critical_speed_spec(spec: dict, where: str) -> dict | None:
    if spec.get("critical_speed") is None:
        return None
    if spec.get("metrics"):
        raise CosimError(f"{where}: critical_speed: a critical-speed batch computes its own columns "
                         f"({', '.join(CRITICAL_SPEED_COLUMNS)}); leave out metrics")
    return check_critical_speed(spec["critical_speed"], f"{where}: critical_speed")


CRITICAL_SPEED_MAX = {"points": 1000, "workers": 64, "bracket": 1.0, "tolerance": 1.0, "stop_time": 1e4}


def check_critical_speed(cs, where: str) -> dict:
    """The settings of a critical-speed search in a study file (keys :data:`CRITICAL_SPEED_KEYS`)."""
    if not isinstance(cs, dict):
        raise CosimError(f"{where}: expected an object with keys from {', '.join(sorted(CRITICAL_SPEED_KEYS))}")
    if set(cs) - CRITICAL_SPEED_KEYS:
        raise CosimError(schema.unknown_keys(where, set(cs) - CRITICAL_SPEED_KEYS, CRITICAL_SPEED_KEYS))
    for k in ("min", "max"):
        if isinstance(cs.get(k), bool) or not isinstance(cs.get(k), (int, float)) or cs[k] <= 0:
            raise CosimError(f"{where}.{k}: expected a speed > 0 [m/s], got {cs.get(k)!r}")
    if cs["min"] >= cs["max"]:
        raise CosimError(f"{where}: expected min < max, got {cs['min']} and {cs['max']} m/s")
    for k, types in (("points", int), ("workers", int), ("bracket", (int, float)),
                     ("tolerance", (int, float)), ("stop_time", (int, float))):
        v = cs.get(k)
        if v is not None and (isinstance(v, bool) or not isinstance(v, types) or v <= 0):
            raise CosimError(f"{where}.{k}: expected a positive {'integer' if types is int else 'number'}, got {v!r}")
        if v is not None and v > CRITICAL_SPEED_MAX.get(k, math.inf):
            raise CosimError(f"{where}.{k}: expected at most {CRITICAL_SPEED_MAX[k]:g}, got {v!r}")
    return dict(cs)


def check_signal(signal: str, base, where: str) -> None:
    """A metric's signal must be ``instance.variable`` of the base orchestration (or master.*)."""
    inst, _, var = signal.partition(".")
    if inst == "master":
        return
    if inst not in base.instances:
        raise CosimError(f"{where}: {signal!r}: no instance {inst!r}; instances are {', '.join(base.instances)}")
    if var not in base.fmus[inst].variables:
        raise CosimError(f"{where}: {signal!r}: {inst!r} has no variable {var!r}; its outputs are "
                         f"{', '.join(base.fmus[inst].names('output'))}")


def make_runner(workers: int = 2, scheduler=None, retries: int = 1, log_dir=None):
    from cosim.studies.runners import DaskRunner, LocalRunner

    if scheduler is not None:
        return DaskRunner(scheduler, retries=retries)
    return LocalRunner(workers, retries=retries, log_dir=log_dir)


MAX_RESULT = 16 << 20  # [bytes] a run's result.json (a few kB)
ROW_KEYS = {"run", "index", "case", "values", "seed", "status", "error", "metrics", "metrics_key", "wall_time_s",
            "attempts", "log"}  # what cosim.studies.worker.row_of writes


def finished_row(run_dir: Path, metrics_key: str, specs: list[dict]) -> dict | None:
    """The stored row of a finished run (metrics recomputed from its log if the list changed), or None."""
    p = run_dir / RESULT
    if not p.is_file() or p.is_symlink() or p.stat().st_size > MAX_RESULT:
        return None  # not a result a run wrote (a FIFO, a link, a huge file): the run is done again
    try:
        row = json.loads(p.read_text())
    except (json.JSONDecodeError, OSError):
        return None
    if not isinstance(row, dict) or row.get("status") != "ok" or not ROW_KEYS <= set(row) or \
            not isinstance(row.get("metrics"), dict):
        return None  # not a result this batch wrote whole: the run is done again
    if row.get("metrics_key") != metrics_key:
        log = run_dir / "run.mcap"
        if not log.exists():
            return None
        try:
            row["metrics"] = compute_metrics(log, specs)
        except CosimError:
            return None
        row["metrics_key"] = metrics_key
        write_json_durably(p, row)
    return row


@contextlib.contextmanager
def _terminated_raises():
    """SIGTERM (in the main thread) raises :class:`RunInterrupted` like SIGINT raises
    KeyboardInterrupt: the runner stops its workers and the batch writes what finished."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise RunInterrupted("interrupted by SIGTERM", "SIGTERM")

    saved = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, saved)


def _folder_lock(out: Path):
    """An exclusive lock on ``out/.batch.lock`` for as long as the returned file is open: one batch
    per output folder (a second is refused, naming the first's process)."""
    import fcntl

    lock = out / ".batch.lock"
    if lock.is_symlink() or (lock.exists() and (not lock.is_file() or lock.stat().st_nlink > 1)):
        raise CosimError(f"{lock}: is a link or not a regular file of its own; cosim keeps the batch's lock "
                         f"there: move it away and run again")
    try:
        f = os.fdopen(os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644), "r+")
    except OSError as e:
        raise CosimError(f"{lock}: cannot lock the batch folder: {e.strerror or e}") from None
    try:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.seek(0)
        pid = f.read().strip() or "?"
        f.close()
        raise CosimError(f"{out}: another batch (process {pid}) is running in this folder; wait for it, or "
                         f"give another --out") from None
    f.seek(0)
    f.truncate()
    f.write(f"{os.getpid()}\n")
    f.flush()
    return f


def execute(runs, payloads, runner, progress: bool = True, desc: str = "runs"):
    """Run the payloads not finished yet through ``runner``; returns (rows in order, skipped)."""
    from tqdm import tqdm

    from cosim.progress import PlainCounter, columns, on_terminal, terminal_sized

    rows, todo = [None] * len(runs), []
    for i, p in enumerate(payloads):
        row = finished_row(Path(p["run_dir"]), p["metrics_key"], p["metrics"])
        if row is not None:
            row.update(index=p["index"], case=p["case"], values=p["values"], seed=p["seed"])
            rows[i] = row
        else:
            todo.append(i)
    failed = [0]
    done = len(runs) - len(todo)
    terminal = progress and on_terminal()
    sized = terminal_sized()  # tqdm hides its bar on a terminal that reports no size: give it 80 x 24
    bar = tqdm(total=len(runs), initial=done, desc=desc, unit="run", file=sys.stderr, disable=not terminal,
               ncols=None if sized else columns(), nrows=None if sized else 24, dynamic_ncols=sized)
    plain = PlainCounter(len(runs), done, desc) if progress and not terminal and todo else None

    got: dict[int, dict] = {}

    def on_row(row):
        got[row["index"]] = row
        failed[0] += row["status"] != "ok"
        bar.set_postfix(failed=failed[0], refresh=False)
        bar.update(1)
        if plain is not None:
            plain.update(row["status"] != "ok")

    try:
        with _terminated_raises():
            new = runner.map([payloads[i] for i in todo], on_row)
    except RunInterrupted as e:  # the rows finished so far go with it, for the summary
        at = {p["index"]: k for k, p in enumerate(payloads)}
        for index, row in got.items():
            rows[at[index]] = row
        e.rows = rows
        raise
    finally:
        bar.close()
    for i, row in zip(todo, new):
        rows[i] = row
    return rows, len(runs) - len(todo)


OWNED = ("batch.json", "summary.csv", "summary.parquet", "best.csv", "runs", "workers")  # what a batch writes in -o


def run(batch: BatchSpec, out_dir=None, workers: int = 2, scheduler=None, retries: int = 1,
        progress: bool = True) -> BatchResult:
    """Run every unfinished run of ``batch``; write the summary; return the rows."""
    out = Path(out_dir) if out_dir else Path("out") / batch.path.stem
    study_runs.check_output_folder(out, study_runs.study_inputs(batch.path, [batch.base], batch.spec, "batch"), OWNED,
                                   ("batch.json", "runs"), "batch")
    out.mkdir(parents=True, exist_ok=True)
    lock = _folder_lock(out)
    try:
        return _run_locked(batch, out, workers, scheduler, retries, progress)
    finally:
        lock.close()


def _run_locked(batch: BatchSpec, out: Path, workers: int, scheduler, retries: int, progress: bool) -> BatchResult:
    write_text(out / "batch.json", json.dumps(batch.spec, indent=2))
    (out / "runs").mkdir(exist_ok=True)  # with batch.json, what makes the folder a batch's (check_output_folder)
    mk = batch.metrics_key
    payloads = [r.payload(study_runs.run_folder(out, r.key), batch.metrics, mk, batch.log_signals)
                for r in batch.runs]
    if batch.critical_speed:
        for p, r in zip(payloads, batch.runs):  # a run's settings are part of its metrics key: changed, it reruns
            p["critical_speed"] = r.extra["critical_speed"]
            p["metrics_key"] = _metrics.key(batch.metrics + [{"critical_speed": p["critical_speed"]}])
    t0 = time.perf_counter()
    runner = make_runner(workers, scheduler, retries, log_dir=out / "workers")
    try:
        rows, skipped = execute(batch.runs, payloads, runner, progress, desc=batch.path.stem)
    except RunInterrupted as e:
        rows = [r if r is not None else row_of(p, "interrupted", f"not finished: the batch was {e}", {}, None, 0,
                                                None) for r, p in zip(e.rows, payloads)]
        done = sum(r["status"] != "interrupted" for r in rows)
        result = BatchResult(rows, out, 0, sum(r["status"] != "ok" for r in rows), time.perf_counter() - t0,
                             batch.reference)
        for r, row in zip(batch.runs, rows):
            row["derived"] = r.extra.get("derived", {})
        write_summary(result, batch.value_keys, batch.metric_names)
        raise RunInterrupted(f"{e}: {done} of {len(rows)} runs finished, the summary of them is in "
                             f"{out / 'summary.csv'}; run the batch again to finish the rest",
                             e.signal_name) from None
    for r, row in zip(batch.runs, rows):
        row["derived"] = r.extra.get("derived", {})
    result = BatchResult(rows, out, skipped, sum(r["status"] != "ok" for r in rows), time.perf_counter() - t0,
                         batch.reference)
    write_summary(result, batch.value_keys, batch.metric_names)
    if batch.best:
        from cosim.studies import best as _best

        result.best = _best.format_table(batch.best, _best.rows(batch.best, rows))
        _best.write_csv(out / "best.csv", batch.best, _best.rows(batch.best, rows))
    return result


def table(rows: list[dict], value_keys: list[str], metric_names: list[str], base: Path | None = None,
          reference: list | None = None):
    """Summary columns and records: index, case, seed, values, metrics (and relative to the
    reference run), status, error, attempts, wall, key, log."""
    relative = [m for m in metric_names if m not in NOT_RELATIVE]
    rel = [f"{m}_rel" for m in relative] if reference else []
    cols = FIXED_COLUMNS + value_keys + metric_names + rel + TAIL_COLUMNS
    recs = []
    for r in rows:
        log = r.get("log")
        if log and base is not None:
            try:
                log = str(Path(log).resolve().relative_to(base.resolve()))
            except ValueError:
                pass
        rec = {"index": r["index"], "case": r["case"], "seed": r["seed"]}
        rec.update({k: r["values"].get(k, r.get("derived", {}).get(k)) for k in value_keys})
        rec.update({m: r["metrics"].get(m) for m in metric_names})
        if reference:
            ref = rows[reference[r["index"]]]["metrics"]
            for m in relative:
                a, b = r["metrics"].get(m), ref.get(m)
                rec[f"{m}_rel"] = a / b if a is not None and b not in (None, 0.0) else None
        rec.update(status=r["status"], error=r["error"], attempts=r["attempts"], wall_time_s=r["wall_time_s"],
                   run=r["run"], log=log)
        recs.append(rec)
    return cols, recs


def write_summary(result: BatchResult, value_keys: list[str], metric_names: list[str]) -> None:
    """``summary.csv`` and ``summary.parquet`` (pyarrow) from the rows, in run order."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols, recs = table(result.rows, value_keys, metric_names, result.out_dir, result.reference)
    with writing(result.out_dir / "summary.csv", what="summary") as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        for rec in recs:
            w.writerow({k: ("" if v is None else v) for k, v in rec.items()})
    arrays = {}
    for c in cols:
        vals = [rec[c] for rec in recs]
        try:
            arrays[c] = pa.array(vals)
        except (pa.ArrowInvalid, pa.ArrowTypeError):  # mixed types across cases: keep them as text
            arrays[c] = pa.array([None if v is None else str(v) for v in vals])
    with writing(result.out_dir / "summary.parquet", what="summary") as tmp:
        pq.write_table(pa.table(arrays), tmp)


def format_summary(result: BatchResult, value_keys: list[str], metric_names: list[str], limit: int = 40) -> str:
    """Plain-text table of the summary (the first ``limit`` runs) and the totals."""
    cols, recs = table(result.rows, value_keys, metric_names, reference=result.reference)
    rel = [f"{m}_rel" for m in metric_names if m not in NOT_RELATIVE] if result.reference else []
    show = ["index", "case", "seed", *value_keys, *metric_names, *rel, "status", "wall_time_s"]
    show = [c for c in show if any(rec[c] not in (None, "") for rec in recs)]

    def fmt(v):
        if v is None:
            return "–"
        return f"{v:.6g}" if isinstance(v, float) else str(v)

    widths = {c: max(len(c), *(len(fmt(rec[c])) for rec in recs[:limit])) for c in show}
    lines = ["  ".join(c.rjust(widths[c]) for c in show)]
    for rec in recs[:limit]:
        lines.append("  ".join(fmt(rec[c]).rjust(widths[c]) for c in show))
    if len(recs) > limit:
        lines.append(f"... {len(recs) - limit} more runs in {result.out_dir / 'summary.csv'}")
    for rec in recs:
        if rec["status"] != "ok":
            lines.append(f"run {rec['index']} ({rec['case'] or rec['run']}) failed: {rec['error']}")
    lines.append(f"{len(recs)} runs ({result.skipped} already finished, {result.failed} failed) in "
                 f"{result.wall_time:.1f} s; summary: {result.out_dir / 'summary.csv'} and summary.parquet")
    return "\n".join(lines)
