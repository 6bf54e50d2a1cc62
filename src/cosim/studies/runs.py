"""From a study file to the list of runs: each run's values, its orchestration and its hash.

A run is the base orchestration with *values* applied.  A value's key is either a ``--set``
path ``instance.param`` or, when its first part is a top-level orchestration key rather than an
instance, a path into the orchestration JSON (``track.speed``, ``stop_time``, ``step_size``,
``algorithm.name``, ``sources.force_step.value``, ``track.file``...).  A run may also get a seed:
an ISO 8608 road generated for it (``track`` generator) or a seed parameter (``seed_parameter``).

Each run's key is a hash of everything that defines it: the orchestration after the values are
applied, with every file it names (track, ``.fmu``) replaced by a hash of its content, the
source key of each built-in FMU (:func:`cosim.fmi.build.source_key`), the track generator and
seed, and the cosim version.  Moving the folders does not change it; editing an FMU's source does.
"""
from __future__ import annotations

import copy
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import cosim
from cosim.fmi import build as fmubuild
from cosim import orchestration as _orch
from cosim.errors import CosimError
from cosim.files import MAX_SPEC, check_not_cache, named_by_orchestration, parse_json, read_text, same_file
from cosim import options, schema
from cosim.execution import algorithms

# what a value's key may name besides INSTANCE.PARAM: the orchestration's own top-level keys
TOP_LEVEL = tuple(k for k in schema.schema("orchestration")["properties"] if k not in ("$schema", "instances",
                                                                                        "connections"))
TRACK_KEYS = {"kind", "class", "G", "ds", "n_min", "n_max", "waviness", "seed"}
_file_hashes: dict[Path, str] = {}
_source_keys: dict[tuple[str, str], str] = {}  # (built-in FMU, its sources folder) -> source_key


@dataclass
class Run:
    """One run of a study: what distinguishes it and what it needs."""

    index: int
    case: str
    values: dict  # key -> value (the run's own --set / JSON-path values, case and grid included)
    seed: int | None
    raw: dict  # orchestration JSON with the JSON-path values applied and absolute file paths
    sets: list[str]  # "instance.param=value" for cosim.run.simulate
    track: dict | None  # ISO 8608 generator (seed included) or None
    key: str = ""
    extra: dict = field(default_factory=dict)

    def payload(self, run_dir: Path, metrics: list[dict], metrics_key: str, log_signals) -> dict:
        """Everything a worker process needs (JSON-serialisable; no shared state)."""
        raw = copy.deepcopy(self.raw)
        if log_signals is not None:
            raw["log"] = dict(raw.get("log", {}), signals=list(log_signals))
        return {"run": self.key, "index": self.index, "case": self.case, "values": self.values,
                "seed": self.seed, "run_dir": str(run_dir), "orchestration": raw, "sets": self.sets,
                "track": self.track, "metrics": metrics, "metrics_key": metrics_key}


def read_json(path: Path, what: str) -> dict:
    """A study file as a dict, or a one-line error naming it."""
    data = parse_json(read_text(path, f"{what} file", MAX_SPEC), path)
    if not isinstance(data, dict):
        raise CosimError(f"{path}: expected a JSON object at the top level")
    return data


def read_study(path: Path, kind: str) -> dict:
    """A batch or optimisation file (``kind``: "batch" or "optimize"): its JSON, valid against its
    schema (:mod:`cosim.schema`)."""
    spec = read_json(path, "batch" if kind == "batch" else "optimisation")
    schema.check(spec, kind, path)
    return spec


def load_base(path: Path, where: str) -> _orch.Orchestration:
    """The base orchestration, loaded and validated once (builds missing built-in FMUs)."""
    try:
        return _orch.load(path)
    except CosimError as e:
        raise CosimError(f"{where}: {e}") from None


def absolute_raw(orch: _orch.Orchestration) -> dict:
    """The orchestration JSON with its track file and ``.fmu`` paths made absolute."""
    raw = copy.deepcopy(orch.raw)
    if raw.get("track", {}).get("file"):
        raw["track"]["file"] = str(_orch.track_file(orch).resolve())
    for name, spec in raw["instances"].items():
        if spec["fmu"].endswith(".fmu"):
            spec["fmu"] = str(_orch.fmu_path(orch, name).resolve())
    return raw


def is_json_path(key: str, raw: dict) -> bool:
    head = key.split(".", 1)[0]
    return head not in raw["instances"] and head in TOP_LEVEL


def check_key(key: str, base: _orch.Orchestration, where: str) -> None:
    """A value's key must name an instance parameter or a top-level orchestration entry."""
    if not isinstance(key, str) or "." not in key and key not in TOP_LEVEL:
        raise CosimError(f"{where}: {key!r}: expected INSTANCE.PARAM or an orchestration key "
                         f"({', '.join(TOP_LEVEL)})")
    if is_json_path(key, base.raw):
        return
    pattern, param = key.split(".", 1)
    names = _orch.match_instances(pattern, base.instances)
    if not names:
        raise CosimError(f"{where}: {key!r}: no instance {pattern!r}; instances are {', '.join(base.instances)} "
                         f"(or an orchestration key: {', '.join(TOP_LEVEL)})")
    for inst in names:  # a glob (rail*.lambda) must name a parameter of every instance it matches
        info = base.fmus[inst]
        params = [n for n, v in info.variables.items() if v.causality == "parameter" and v.variability != "constant"]
        settable = params + [n for n, v in info.variables.items() if v.causality == "input"] + list(info.arrays)
        if param not in settable:  # as in a run: an input or a whole FMI 3.0 array may be given too
            raise CosimError(f"{where}: {key!r}: {inst!r} has no parameter {param!r}; its parameters are "
                             f"{', '.join(params)}")


def check_option_value(key: str, value, where: str) -> None:
    """A value at a run option's JSON path (``step_size``, ``track.speed`` …) is checked as the
    option checks it (:mod:`cosim.options`) when the run is made, before it is handed to a worker."""
    opt = options.BY_JSON.get(key)
    if opt is not None:
        opt.check(value, f"{where}: {key!r}")
    if opt is options.ALGORITHM:
        algorithms.get(value, f"{where}: {key!r}:")


def set_json_path(raw: dict, key: str, value, where: str) -> None:
    parts = key.split(".")
    if parts[0] == "algorithm" and isinstance(raw.get("algorithm"), str):
        raw["algorithm"] = {"name": raw["algorithm"]}
    node = raw
    for p in parts[:-1]:
        node = node.setdefault(p, {})
        if not isinstance(node, dict):
            raise CosimError(f"{where}: {key!r}: {p!r} is not an object in the orchestration")
    node[parts[-1]] = value


def set_string(key: str, value) -> str:
    """``--set`` text whose parsed value has the JSON value's type (6 → int, 6.0 → float)."""
    if isinstance(value, bool):
        return f"{key}={'true' if value else 'false'}"
    if isinstance(value, float):
        return f"{key}={value!r}"
    return f"{key}={value}"


def _source_key(name: str) -> str:
    """fmubuild.source_key, once per process and sources folder (it reads every kernel file)."""
    key = (name, str(fmubuild.sources_dir()))
    if key not in _source_keys:
        _source_keys[key] = fmubuild.source_key(name)
    return _source_keys[key]


def _file_hash(path: Path) -> str:
    path = Path(path)
    if path not in _file_hashes:
        if not path.is_file():
            raise CosimError(f"{path}: is not a regular file; a study hashes the files its runs read")
        with open(path, "rb") as f:
            _file_hashes[path] = "sha256:" + hashlib.file_digest(f, "sha256").hexdigest()
    return _file_hashes[path]


def run_key(raw: dict, sets: list[str], track: dict | None) -> str:
    """Hash of a run's full configuration (file contents and FMU sources, not their paths)."""
    hashed = copy.deepcopy(raw)
    if track is None and hashed.get("track", {}).get("file"):
        hashed["track"]["file"] = _file_hash(hashed["track"]["file"])
    elif track is not None:
        hashed["track"]["file"] = "generated"
    fmus = {}
    for name, spec in hashed["instances"].items():
        ref = spec["fmu"]
        if ref.endswith(".fmu"):
            spec["fmu"] = fmus[name] = _file_hash(ref)
        else:
            fmus[name] = _source_key(ref) if ref in fmubuild.BUILTINS else ref
    text = json.dumps({"format": 1, "cosim": cosim.__version__, "orchestration": hashed, "sets": sorted(sets),
                       "track_generator": track, "fmus": fmus}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def make_run(index: int, case: str, values: dict, seed, base_raw: dict, track_spec: dict | None,
             seed_parameter: str | None, where: str) -> Run:
    """Apply ``values`` (and the seed) to the base orchestration; hash the result."""
    raw = copy.deepcopy(base_raw)
    sets = []
    values = dict(values)
    if seed is not None and seed_parameter:
        values[seed_parameter] = seed
    for k, v in values.items():
        if is_json_path(k, raw):
            check_option_value(k, v, where)
            set_json_path(raw, k, v, where)
        else:
            sets.append(set_string(k, v))
    track = None
    if track_spec is not None:
        if not raw.get("track"):
            raise CosimError(f"{where}: track: the base orchestration has no track to generate a road for")
        track = dict(track_spec)
        if seed is not None and not seed_parameter:
            track["seed"] = seed
        start = float(raw.get("start_time", 0.0))
        offsets = [float(i.get("offset", 0.0)) for i in raw["track"].get("inputs", [])]
        track["length"] = (float(raw["track"]["speed"]) * (float(raw["stop_time"]) - start)
                           + float(raw["track"].get("start_distance", 0.0)) + max(offsets + [0.0]) + 1.0)
    run = Run(index, case, values, seed, raw, sets, track)
    run.key = run_key(raw, sets, track)
    return run


def check_track_spec(spec, where: str) -> dict | None:
    if spec is None:
        return None
    if not isinstance(spec, dict):
        raise CosimError(f"{where}: expected an object such as {{\"kind\": \"iso8608\", \"class\": \"C\"}}")
    extra = set(spec) - TRACK_KEYS
    if extra:
        raise CosimError(schema.unknown_keys(where, extra, TRACK_KEYS))
    if spec.get("kind", "iso8608") != "iso8608":
        raise CosimError(f"{where}.kind: {spec['kind']!r}: only 'iso8608' roads are generated per run")
    return dict(spec, kind="iso8608")


def study_inputs(path, bases: list, spec: dict, what: str = "study") -> list[tuple[Path, str]]:
    """Every file a study reads: the study file, its base orchestration(s) (``bases``: loaded
    orchestrations) with their FMU and track files, and any case's own orchestration."""
    out = [(Path(path), f"the {what} file read")]
    for base in bases:
        out += [(p, f"the {what}'s base orchestration" if name == "the orchestration read" else name)
                for p, name in named_by_orchestration(base.path, base.raw)]
    for case in spec.get("cases", []) if isinstance(spec.get("cases"), list) else []:
        if isinstance(case, dict) and isinstance(case.get("orchestration"), str):
            out.append((Path(path).parent / case["orchestration"], "a case's orchestration"))
    return out


def check_output_folder(out: Path, inputs, owned: tuple[str, ...], marks: tuple[str, ...], what: str) -> None:
    """``out`` as a study's output folder: not a file; if it exists and holds anything, it must be this
    kind of study's folder (it has every one of ``marks``: what the study writes first); and none of
    ``inputs`` may be a file the study writes there (``owned``: its names, folders included)."""
    if out.exists() and not out.is_dir():
        raise CosimError(f"-o {out}: is a file; expected the {what}'s output folder (made if missing)")
    check_not_cache(out, folder=True)
    if out.is_dir() and not all((out / m).exists() for m in marks) and \
            any(f.name != ".batch.lock" for f in out.iterdir()):
        raise CosimError(f"-o {out}: holds files but not the {' and '.join(marks)} of a {what}, so it is not a "
                         f"{what}'s folder; cosim would write {', '.join(owned)} into it; give a new or empty "
                         f"folder")
    for p, name in inputs:
        for own in owned:
            target = out / own
            inside = target.is_dir() and Path(p).resolve().is_relative_to(target.resolve())
            if inside or same_file(target, Path(p)):
                raise CosimError(f"-o {out}: the {what} writes {target}, which is {name} ({p}); give another "
                                 f"output folder")


def run_folder(out: Path, key: str) -> Path:
    """``out/runs/KEY``, the folder a study's run writes in: neither it nor ``runs`` may be a link (its
    files would land wherever the link points)."""
    runs = out / "runs"
    for p in (runs, runs / key):
        if p.is_symlink() or (p.exists() and not p.is_dir()):
            raise CosimError(f"{p}: is a link or not a folder; cosim writes the study's runs there: move it "
                             f"away and run again")
    return runs.resolve() / key
