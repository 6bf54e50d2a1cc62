"""``cosim optimize OPT.json``: minimise a metric over bounded parameters, with constraints on others.

OPT.json (paths relative to the file)::

    {"description": "what is optimised and why",
     "orchestration": "quarter_car_parallel_inerter.json",
     "set": {"algorithm.name": "implicit"},                   # applied to every evaluation
     "parameters": {"strut.b": [0, 20], "strut.c": [500, 4000]},   # bounds of the design variables
     "objective": {"name": "rms_body_acc", "fn": "rms", "signal": "body.top.z.a"},
     "constraints": [{"name": "peak_defl", "fn": "peak", "signal": "strut.deflection", "max": 0.11},
                     {"name": "rms_load", "fn": "rms", "signal": "tyre.load", "max_relative": 1.1}],
     "track": {"kind": "iso8608", "class": "C"}, "seed": 1,   # optional generated road
     "optimizer": {"maxiter": 20, "popsize": 8, "seed": 1, "tol": 0.01}}

Constraints bound a metric by ``max`` / ``min`` or relative to the default design (the base
orchestration with ``set``): ``max_relative`` / ``min_relative`` (e.g. 003: RMS acceleration
≤ 1.1 × default).

The 003 study's form, a design quantity minimised under comfort limits in several running
conditions, is written with three more keys::

     "objective": {"name": "pys", "expr": "2 * bogie1.b1**2 * p1l.k_x"},   # parameters only, no run
     "design_set": {"p[1-4][lr].network_y": "k || (k2 + (c || b))"},   # candidates only, not the default
     "conditions": [{"name": "0.5 at 33.5", "set": {"rail[1-4].lambda": 0.5, "track.speed": 33.5},
                     "bounds": {"rms_floor": {"max_relative": 1.0}}}, ...]

The critical speed as the objective (maximised; each evaluation a critical-speed search, no
constraints)::

     "objective": {"name": "v_cr", "critical_speed": {"min": 80, "max": 200, "points": 3, "stop_time": 3}}

Every design is run once per condition; each constraint holds in every condition, relative to
the default design in the same condition, with the condition's ``bounds`` in place of the
constraint's own where given.  A metric objective is the mean over the conditions; an ``expr``
objective is arithmetic of the design's parameters (:mod:`cosim.studies.derived`).  The optimiser is scipy's differential evolution; each generation's designs
are one batch through the local or Dask runner (``workers=`` map), every evaluation a logged,
resumable run in ``OUT/runs``.  An infeasible design scores above the default design's
objective, more the more it violates; a failed run scores 100 × that.  Progress goes to
``OUT/progress.jsonl``; the best feasible design is written as a runnable orchestration.
"""
from __future__ import annotations

import copy
import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim import orchestration as _orch
from cosim import schema
from cosim.errors import CosimError
from cosim.files import check_target, open_own, write_text
from cosim.studies import batch as _batch
from cosim.studies import derived as _derived
from cosim.studies import metrics as _metrics
from cosim.studies import runs as study_runs

CONDITION_KEYS = {"name", "set", "bounds"}
BOUND_KEYS = ("max", "min", "max_relative", "min_relative")


@dataclass
class Study:
    path: Path
    spec: dict
    base: object
    base_raw: dict
    common: dict
    bounds: dict  # key -> (low, high)
    objective: dict
    constraints: list[dict]
    track: dict | None
    seed: int | None
    optimizer: dict
    design_set: dict = field(default_factory=dict)
    conditions: list = field(default_factory=lambda: [("", {}, {})])  # (name, values, bounds by constraint)
    objective_expr: object = None  # parsed "expr" objective, or None for a metric objective
    critical_speed: dict | None = None  # a V_cr objective's search settings (maximised)

    @property
    def metric_specs(self) -> list[dict]:
        strip = lambda c: {k: v for k, v in c.items() if k not in BOUND_KEYS}  # noqa: E731
        own = [] if self.objective_expr is not None or self.critical_speed else [self.objective]
        return [*own, *(strip(c) for c in self.constraints)]

    def label(self, name: str, condition: str) -> str:
        """Name of a metric in one condition in the flat results (``name[condition]``)."""
        return f"{name}[{condition}]" if len(self.conditions) > 1 or condition else name


@dataclass
class OptimizeResult:
    best_values: dict
    best_metrics: dict
    feasible: bool
    default_metrics: dict
    evaluations: int
    generations: int
    out_dir: Path
    output: Path | None
    wall_time: float
    message: str


def load(path, extra: dict | None = None) -> Study:
    """Read and check OPT.json; ``extra``: values set on every evaluation besides the file's ``set``."""
    path = Path(path)
    spec = study_runs.read_study(path, "optimize")
    if extra:
        spec["set"] = {**spec.get("set", {}), **extra}
    base = study_runs.load_base(path.parent / spec["orchestration"], f"{path}: orchestration")
    common = spec.get("set", {})  # the file's shape is its schema's (cosim/schema/optimize.schema.json)
    bounds = {}
    for k, b in spec["parameters"].items():
        if not b[0] < b[1]:
            raise CosimError(f"{path}: parameters.{k}: expected [low, high] with low < high, got {b!r}")
        bounds[k] = (float(b[0]), float(b[1]))
    for k in [*common, *bounds]:
        study_runs.check_key(k, base, str(path))
    for k in bounds:  # the optimiser varies numbers
        if study_runs.is_json_path(k, base.raw):
            continue
        pattern, param = k.split(".", 1)
        for inst in _orch.match_instances(pattern, base.instances):
            var = base.fmus[inst].variables.get(param)
            if var is not None and var.type not in ("Real", "Integer"):
                raise CosimError(f"{path}: parameters.{k}: {inst}.{param} is a {var.type} parameter; an "
                                 f"optimisation varies Real or Integer ones")
    design_set = spec.get("design_set", {})
    for k in design_set:
        study_runs.check_key(k, base, f"{path}: design_set")
    objective, objective_expr, cs = spec["objective"], None, None
    if isinstance(objective, dict) and "critical_speed" in objective:
        if set(objective) != {"name", "critical_speed"} or not isinstance(objective["name"], str):
            raise CosimError(f"{path}: objective: a critical-speed objective is {{\"name\", \"critical_speed\"}}, "
                             f"got {objective!r}")
        cs = _batch.check_critical_speed(objective["critical_speed"], f"{path}: objective.critical_speed")
        if spec.get("constraints") or spec.get("conditions"):
            raise CosimError(f"{path}: a critical-speed objective takes no constraints or conditions (a search "
                             f"has no single log to measure them on)")
    elif isinstance(objective, dict) and "expr" in objective:
        if set(objective) != {"name", "expr"} or not isinstance(objective["name"], str):
            raise CosimError(f"{path}: objective: an expression objective is {{\"name\", \"expr\"}}, got {objective!r}")
        objective_expr = _derived.parse(objective["expr"], base, f"{path}: objective.expr")
    else:
        objective = _metrics.check(objective, f"{path}: objective")
    constraints = spec.get("constraints", [])
    for i, c in enumerate(constraints):
        where = f"{path}: constraints[{i}]"
        _metrics.check({k: v for k, v in c.items() if k not in BOUND_KEYS}, where)
    names = [objective["name"], *(c["name"] for c in constraints)]
    if len(set(names)) != len(names):
        raise CosimError(f"{path}: objective and constraint names must be unique, got {names}")
    for i, m in enumerate([objective, *constraints]):
        if i == 0 and (objective_expr is not None or cs is not None):
            continue
        for s in _metrics.signals(m):
            _batch.check_signal(s, base, f"{path}: {'objective' if i == 0 else f'constraints[{i - 1}]'}.signal")
    conditions = _conditions(spec.get("conditions"), base, [c["name"] for c in constraints], path)
    opt = spec.get("optimizer", {})
    n_runs = int(opt.get("popsize", 8)) * len(bounds) * (int(opt.get("maxiter", 20)) + 1) * max(1, len(conditions))
    if n_runs > _batch.MAX_RUNS:
        raise CosimError(f"{path}: optimizer: popsize × parameters × (maxiter + 1) × conditions = {n_runs:.3g} runs "
                         f"at most, more than the {_batch.MAX_RUNS:.0e} a study may take; lower popsize or maxiter")
    seed = spec.get("seed")
    return Study(path, spec, base, study_runs.absolute_raw(base), common, bounds, objective, constraints,
                 study_runs.check_track_spec(spec.get("track"), f"{path}: track"), seed, opt, design_set, conditions,
                 objective_expr, cs)


def _conditions(spec, base, constraint_names: list[str], path: Path) -> list:
    """The running conditions: (name, values, bounds by constraint name); one unnamed by default."""
    if spec is None:
        return [("", {}, {})]
    if not isinstance(spec, list) or not spec:
        raise CosimError(f"{path}: conditions: expected a list of {{\"name\", \"set\", \"bounds\"}}")
    out = []
    for i, c in enumerate(spec):
        where = f"{path}: conditions[{i}]"
        if not isinstance(c, dict) or set(c) - CONDITION_KEYS or not isinstance(c.get("name"), str) or not c["name"]:
            raise CosimError(f"{where}: expected {{\"name\": \"...\", \"set\": {{...}}, \"bounds\": {{...}}}}, "
                             f"got {c!r}")
        values = c.get("set", {})
        if not isinstance(values, dict):
            raise CosimError(f"{where}.set: expected an object of {{\"instance.param\": value}}")
        for k in values:
            study_runs.check_key(k, base, f"{where}.set")
        bounds = c.get("bounds", {})
        if not isinstance(bounds, dict):
            raise CosimError(f"{where}.bounds: expected {{\"constraint name\": {{\"max_relative\": 1.0}}}}")
        for name, b in bounds.items():
            if name not in constraint_names:
                raise CosimError(f"{where}.bounds.{name}: no constraint {name!r}; constraints are "
                                 f"{', '.join(constraint_names) or 'none'}")
            if isinstance(b, dict) and set(b) - set(BOUND_KEYS):
                raise CosimError(schema.unknown_keys(f"{where}.bounds.{name}", set(b) - set(BOUND_KEYS), BOUND_KEYS))
            if not isinstance(b, dict) or not b or not all(isinstance(x, (int, float)) for x in b.values()):
                raise CosimError(f"{where}.bounds.{name}: expected numeric bounds among {', '.join(BOUND_KEYS)}")
        out.append((c["name"], values, bounds))
    names = [n for n, _, _ in out]
    if len(set(names)) != len(names):
        raise CosimError(f"{path}: conditions: names must be unique, got {names}")
    return out


def violation(study: Study, metrics: dict, default: dict, bounds: dict | None = None) -> float:
    """Sum of relative constraint violations in one condition (0 when feasible); ``bounds``
    replaces the bounds of the constraints it names."""
    v = 0.0
    for c in study.constraints:
        g = metrics.get(c["name"])
        if g is None or not np.isfinite(g):
            return float("inf")
        if bounds and c["name"] in bounds:
            c = {"name": c["name"], **bounds[c["name"]]}
        for kind in BOUND_KEYS:
            if kind not in c:
                continue
            limit = float(c[kind]) * (default[c["name"]] if kind.endswith("_relative") else 1.0)
            scale = max(abs(limit), 1e-300)
            excess = (g - limit) if kind.startswith("max") else (limit - g)
            v += max(0.0, excess / scale)
    return v


class Evaluator:
    """The ``workers=`` map of differential evolution: one batch of runs per generation (each
    design once per condition)."""

    def __init__(self, study: Study, runner, out: Path, progress: bool):
        self.study, self.runner, self.out, self.progress = study, runner, out, progress
        self.specs = study.metric_specs
        self.mkey = _metrics.key(self.specs + ([{"critical_speed": study.critical_speed}]
                                               if study.critical_speed else []))
        self.log_signals = sorted({s for m in self.specs for s in _metrics.signals(m)})
        self.keys = list(study.bounds)
        self.default: dict = {}  # condition -> metrics of the default design
        self.default_objective = 0.0
        self.records: list[dict] = []
        self.generation = 0

    def values(self, design: dict, condition: dict, default: bool) -> dict:
        """A run's values: common, the condition's, the design set (candidates only), the design."""
        st = self.study
        return {**st.common, **condition, **({} if default else st.design_set), **design}

    def rows(self, designs: list[dict], desc: str, default: bool = False) -> list[dict]:
        """Per design: {condition: result row}."""
        st = self.study
        runs = []
        for d in designs:
            for cname, cvalues, _ in st.conditions:
                runs.append(study_runs.make_run(len(runs), cname or desc, self.values(d, cvalues, default), st.seed, st.base_raw, st.track, None,
                                          str(st.path)))
        payloads = [r.payload(study_runs.run_folder(self.out, r.key), self.specs, self.mkey, self.log_signals)
                    for r in runs]
        for pl in payloads:
            if st.critical_speed:
                pl["critical_speed"] = st.critical_speed
        rows, _ = _batch.execute(runs, payloads, self.runner, self.progress, desc=desc)
        n = len(st.conditions)
        return [{c[0]: rows[i * n + j] for j, c in enumerate(st.conditions)} for i in range(len(designs))]

    def objective(self, design: dict, by_condition: dict, default: bool = False) -> float:
        """The objective of a design: the mean over the conditions."""
        st, vals = self.study, []
        for cname, cvalues, _ in st.conditions:
            if st.objective_expr is not None:
                vals.append(_derived.evaluate(st.objective_expr, self.values(design, cvalues, default), st.base,
                                              f"{st.path}: objective.expr"))
            elif st.critical_speed:  # maximised: minimise −V_cr (V_cr beyond the range counts as its end)
                vals.append(-by_condition[cname]["metrics"]["v_cr_bound"])
            else:
                vals.append(by_condition[cname]["metrics"][st.objective["name"]])
        return float(np.mean(vals))

    def flat(self, f: float, by_condition: dict) -> dict:
        """The objective and each constraint metric in each condition, as one dict."""
        out = {self.study.objective["name"]: -f if self.study.critical_speed else f}
        for cname, row in by_condition.items():
            for c in self.study.constraints:
                out[self.study.label(c["name"], cname)] = row["metrics"].get(c["name"])
        return out

    def violation(self, by_condition: dict) -> float:
        return sum(violation(self.study, by_condition[c]["metrics"], self.default[c], b)
                   for c, _, b in self.study.conditions)

    def score(self, f: float | None, v: float) -> float:
        f_def = self.default_objective
        f0 = abs(f_def) or 1.0
        if f is None:
            return 100.0 * f0 + abs(f_def)
        if v == 0.0:
            return f
        return max(f, f_def) + f0 * (1.0 + 10.0 * min(v, 1e6))

    def __call__(self, _func, population):
        designs = [{k: float(x) for k, x in zip(self.keys, xs)} for xs in population]
        scores = []
        for d, by_c in zip(designs, self.rows(designs, f"generation {self.generation}")):
            failed = [r for r in by_c.values() if r["status"] != "ok"]
            f = None if failed else self.objective(d, by_c)
            if f is not None and not np.isfinite(f):  # a search that failed numerically: scored as a failed run
                f, failed = None, [dict(r, status="failed", error="critical-speed search failed numerically")
                                   for r in by_c.values()]
            v = float("inf") if failed else self.violation(by_c)
            scores.append(self.score(f, v))
            self.records.append({"generation": self.generation, "values": d,
                                 "status": failed[0]["status"] if failed else "ok",
                                 "error": failed[0]["error"] if failed else None,
                                 "metrics": {} if failed else self.flat(f, by_c), "score": scores[-1],
                                 "feasible": not failed and v == 0.0, "run": [r["run"] for r in by_c.values()]})
        self.generation += 1
        return scores

    def best(self) -> dict | None:
        feasible = [r for r in self.records if r["feasible"]]
        pool = feasible or [r for r in self.records if r["status"] == "ok"]
        return min(pool, key=lambda r: r["score"]) if pool else None


def write_design(study: Study, values: dict, metrics: dict, output: Path) -> Path:
    """The base orchestration with ``values`` applied, paths relative to ``output``'s folder."""
    raw = copy.deepcopy(study.base_raw)
    for k, v in values.items():
        if study_runs.is_json_path(k, raw):
            study_runs.set_json_path(raw, k, v, str(study.path))
        else:
            _orch.set_parameter(raw, *k.split(".", 1), v)  # p[1-4][lr].k_x: each instance it names
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    here = output.parent.resolve()
    if raw.get("track", {}).get("file"):
        raw["track"]["file"] = os.path.relpath(raw["track"]["file"], here)
    for spec in raw["instances"].values():
        if spec["fmu"].endswith(".fmu"):
            spec["fmu"] = os.path.relpath(spec["fmu"], here)
    shown = ", ".join(f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = {v}" for k, v in values.items())
    got = ", ".join(f"{k} = {v:.6g}" for k, v in metrics.items())
    raw["description"] = (f"Best design found by cosim optimize {study.path.name} ({study.spec.get('description', '')}"
                          f"): {shown}; metrics {got}. Base: {study.base.description}")
    named = [c for c, _, _ in study.conditions if c]
    if named:
        raw["description"] += (f" Evaluated in the conditions {', '.join(named)} (this file keeps the base's); "
                               f"metric[condition] as named there.")
    if study.track is not None:
        raw["description"] += (f" The optimisation ran on a generated ISO 8608 road (seed {study.seed}); this file "
                               f"keeps the base track.")
    return write_text(output, json.dumps(raw, indent=2) + "\n",
                      study_runs.study_inputs(study.path, [study.base], study.spec, "optimisation"), "orchestration")


def run(study: Study, out_dir=None, workers: int = 2, scheduler=None, progress: bool = True,
        output=None) -> OptimizeResult:
    """Run the optimisation; write ``progress.jsonl`` and the best design; return the result."""
    from scipy.optimize import differential_evolution

    out = Path(out_dir) if out_dir else Path("out") / study.path.stem
    inputs = study_runs.study_inputs(study.path, [study.base], study.spec, "optimisation")
    owned = ("progress.jsonl", "runs", "workers") + (() if output else ("best.json",))
    study_runs.check_output_folder(out, inputs, owned, ("progress.jsonl", "runs"), "optimisation")
    if output:  # refused now, not after every evaluation has run
        check_target(output, inputs, "orchestration", "--output")
    out.mkdir(parents=True, exist_ok=True)
    log = open_own(out / "progress.jsonl", "w")  # first: with runs/, what makes the folder an optimisation's
    (out / "runs").mkdir(exist_ok=True)
    runner = _batch.make_runner(workers, scheduler, log_dir=out / "workers")
    ev = Evaluator(study, runner, out, progress)
    t0 = time.perf_counter()
    default_rows = ev.rows([{}], "default design", default=True)[0]
    for cname, row in default_rows.items():
        if row["status"] != "ok":
            raise CosimError(f"{study.path}: the default design failed{f' in condition {cname!r}' if cname else ''}: "
                             f"{row['error']}")
    ev.default = {c: row["metrics"] for c, row in default_rows.items()}
    ev.default_objective = ev.objective({}, default_rows, default=True)
    if not np.isfinite(ev.default_objective):
        raise CosimError(f"{study.path}: the default design's {study.objective['name']} is not a number "
                         f"(a critical-speed search that failed numerically?); see {out / 'runs'}")
    default_flat = ev.flat(ev.default_objective, default_rows)

    def note(text, record):
        print(text, file=sys.stderr, flush=True)
        log.write(json.dumps(record, default=str) + "\n")
        log.flush()
        os.fsync(log.fileno())

    note("default design: " + ", ".join(f"{k} = {v:.6g}" for k, v in default_flat.items()),
         {"default": default_flat})

    def callback(intermediate_result=None, *args):
        b = ev.best()
        if b is not None:
            note(f"generation {ev.generation - 1}: best {study.objective['name']} = "
                 f"{b['metrics'][study.objective['name']]:.6g} ({'feasible' if b['feasible'] else 'infeasible'}) at "
                 + ", ".join(f"{k} = {v:.6g}" for k, v in b["values"].items()),
                 {"generation": ev.generation - 1, "evaluations": len(ev.records), "best": b})

    o = study.optimizer
    res = differential_evolution(lambda x: float("nan"), list(study.bounds.values()), workers=ev,
                                 updating="deferred", polish=False, maxiter=int(o.get("maxiter", 20)),
                                 popsize=int(o.get("popsize", 8)), seed=o.get("seed", 1), tol=float(o.get("tol", 0.01)),
                                 atol=float(o.get("atol", 0.0)), mutation=o.get("mutation", (0.5, 1.0)),
                                 recombination=float(o.get("recombination", 0.7)), init=o.get("init", "latinhypercube"),
                                 callback=callback)
    log.close()
    b = ev.best()
    if b is None:
        raise CosimError(f"{study.path}: every evaluation failed; see {out / 'runs'}")
    path = write_design(study, {**study.common, **study.design_set, **b["values"]}, b["metrics"],
                        Path(output) if output else out / "best.json")
    return OptimizeResult(b["values"], b["metrics"], b["feasible"], default_flat,
                          (len(ev.records) + 1) * len(study.conditions), ev.generation, out, path,
                          time.perf_counter() - t0, str(res.message))


def format_result(res: OptimizeResult) -> str:
    w = max(24, *(len(k) for k in [*res.best_metrics, *res.best_values]))
    lines = [f"{'':{w}s} {'default':>12s} {'best':>12s}"]
    for k, v in res.best_metrics.items():
        lines.append(f"{k:{w}s} {res.default_metrics.get(k, float('nan')):12.6g} {v:12.6g}")
    for k, v in res.best_values.items():
        lines.append(f"{k:{w}s} {'':>12s} {v:12.6g}")
    lines.append(f"{'feasible' if res.feasible else 'NO feasible design found'}; {res.evaluations} runs in "
                 f"{res.generations} generations, {res.wall_time:.1f} s ({res.message})")
    lines.append(f"best design: {res.output} (cosim run {res.output})")
    return "\n".join(lines)
