"""Orchestration JSON: schema validation, overrides, FMU resolution, port expansion.

Every error names the file and the JSON path and says what was expected, e.g.
``quarter.json: connections[3].to: 'strut.top.z.F' is not an input of 'strut'; its inputs are …``.
"""
from __future__ import annotations

import copy
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from cosim.coupling.impedance import is_impedance
from cosim.execution import algorithms, grid as _grid
from cosim.fmi import build as fmubuild
from cosim.errors import CosimError, shown
from cosim.files import MAX_SPEC, parse_json, read_text
from cosim.fmi.model import EXACT, FLOAT32_MAX, INT_RANGE, FmuInfo, flatten
from cosim.patterns import matches
from cosim import options, schema
from cosim.execution.stepcontrol import StepSpec

DEFAULT_ENERGY_WARNING = 0.02  # an element's net coupling energy / the energy that crossed its connections


@dataclass
class Connection:
    """One scalar connection: the sum of ``sources`` outputs drives input ``target``."""

    sources: list[str]  # "instance.variable"
    target: str
    where: str  # JSON path it came from


@dataclass
class TrackInput:
    target: str  # "instance.variable"
    column: str
    offset: float
    quantity: str  # "x" value, "v" rate (speed·slope)
    where: str


@dataclass
class Orchestration:
    path: Path
    raw: dict
    instances: dict[str, dict]
    start_time: float
    stop_time: float
    step_size: float
    algorithm: str
    extrapolation: int
    order: list[str] | None
    solve_initial_loops: bool
    track: dict | None
    log_patterns: list[str]
    decimation: int
    log_interval: float | None = None  # [s] log a point every this long (None: every decimation-th step)
    implicit: dict = field(default_factory=dict)  # tolerance, max_iterations, acceleration, min_step_size
    impedance: bool = False  # explicit masters: bodies integrate with their attachments' K, C, B
    energy_warning: float = DEFAULT_ENERGY_WARNING
    energy_monitor: bool = True  # on, and the algorithm's coupling is one it can watch
    step: StepSpec | None = None  # run by tolerance (None: fixed steps of step_size)
    fmus: dict[str, FmuInfo] = field(default_factory=dict)
    connections: list[Connection] = field(default_factory=list)
    track_inputs: list[TrackInput] = field(default_factory=list)
    source_inputs: list = field(default_factory=list)  # cosim.coupling.sources.SourceInput
    driven_by: dict = field(default_factory=dict)  # input -> JSON path of what drives it

    @property
    def gauss_seidel(self) -> bool:
        """Instances step in dependency order (auto and gauss-seidel), else all on predicted inputs."""
        return algorithms.get(self.algorithm).gauss_seidel

    @property
    def description(self) -> str:
        return self.raw.get("description", "")

    def parameters(self, instance: str) -> dict:
        return self.instances[instance].get("parameters", {})

    def scalar_parameters(self, instance: str) -> dict:
        """The instance's parameters with every whole FMI 3.0 array given as its elements."""
        info, out = self.fmus[instance], {}
        for pname, value in self.parameters(instance).items():
            if pname in info.arrays:
                out.update(zip(info.arrays[pname], flatten(value)))
            else:
                out[pname] = value
        return out

    def logged(self, signal: str) -> bool:
        return any(matches(signal, p) for p in self.log_patterns)


def match_instances(pattern: str, instances) -> list[str]:
    """Instances named ``pattern``, or matching it when it is a glob (``rail*``, ``p?l``)."""
    if any(ch in pattern for ch in "*?["):
        return [n for n in instances if matches(n, pattern)]
    return [pattern] if pattern in instances else []


def set_parameter(raw: dict, pattern: str, param: str, value) -> list[str]:
    """Set ``param`` on every instance of ``raw`` that ``pattern`` names; return their names."""
    names = match_instances(pattern, raw["instances"])
    for name in names:
        raw["instances"][name].setdefault("parameters", {})[param] = value
    return names


def parse_value(text: str):
    """Value of a ``--set`` override: number, true/false, or string (an FMI 3.0 array's JSON list is
    read once the variable is known to be an array: :func:`_json_list`)."""
    low = text.strip().lower()
    if low in ("true", "false"):
        return low == "true"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


MAX_INSTANCES = 1000  # FMU instances of one system (planning grows faster than linearly with them)


def load(path, sets: list[str] = (), stop_time: float | None = None, step_size: float | None = None,
         algorithm: str | None = None, extrapolation: int | None = None, sources: list[str] = (),
         speed: float | None = None, raw: dict | None = None, tolerance: float | None = None,
         max_step: float | None = None, log_interval: float | None = None) -> Orchestration:
    """Read, override and validate an orchestration; resolve its FMUs and connections.
    ``raw``: the orchestration as a dict already read from ``path`` (e.g. an SSP archive's)."""
    path = Path(path)
    if raw is None:
        raw = parse_json(read_text(path, "orchestration file", MAX_SPEC), path)
    raw = copy.deepcopy(raw)
    schema.check(raw, "orchestration", path)

    if len(raw["instances"]) > MAX_INSTANCES:
        raise CosimError(f"{path}: instances: {len(raw['instances'])} of them, more than the {MAX_INSTANCES} a "
                         f"system may have")
    _apply_overrides(raw, path, sets, sources, stop_time, step_size, algorithm, extrapolation, speed)
    _apply_step_overrides(raw, path, step_size, tolerance, max_step)
    if log_interval is not None:
        raw.setdefault("log", {})["interval"] = options.LOG_INTERVAL.check(log_interval)
    alg = raw["algorithm"]
    scheme = algorithms.get(alg["name"], f"{path}: algorithm.name")

    start = float(raw.get("start_time", 0.0))
    if raw.get("track", {}).get("run_length") and stop_time is None:
        raw["stop_time"] = start + float(raw["track"]["run_length"]) / float(raw["track"]["speed"])
    stop = float(raw["stop_time"])
    step = StepSpec.of(raw["step"], raw.get("step_size"), f"{path}: step") if "step" in raw else None
    h = float(raw["step_size"]) if "step_size" in raw else step.initial
    if not math.isfinite(start):
        raise CosimError(f"{path}: start_time: expected a finite number, got {start}")
    for opt, val in ((options.STOP_TIME, stop), (options.STEP_SIZE, h)):
        opt.check(val, f"{path}: {opt.json}")  # as the option checks it (an override was, already)
    if stop <= start:
        raise CosimError(f"{path}: stop_time: expected a stop time after start_time {start} s, got {stop}")
    if h > (stop - start) * (1 + 1e-9):
        raise CosimError(f"{path}: step_size: {h:g} s is longer than the run {start:g}–{stop:g} s")
    _grid.check_count(path, start, stop, step.max if step else h, adaptive=step is not None)
    log = raw.get("log", {})
    orch = Orchestration(path=path, raw=raw, instances=raw["instances"], start_time=start, stop_time=stop,
                         step_size=h, algorithm=alg["name"], extrapolation=int(alg.get("extrapolation", 1)),
                         order=alg.get("order"), solve_initial_loops=bool(alg.get("solve_initial_loops", True)),
                         track=raw.get("track"), log_patterns=log.get("signals", ["*"]),
                         decimation=int(log.get("decimation", 1)), log_interval=_log_interval(path, log, start, stop,
                                                                                              h, step),
                         implicit=alg,
                         impedance=bool(alg.get("impedance", scheme.impedance)),
                         energy_warning=float(alg.get("energy_warning", DEFAULT_ENERGY_WARNING)),
                         energy_monitor=bool(alg.get("energy_monitor", True)) and scheme.energy_monitor,
                         step=step)
    if orch.impedance and scheme.rolls_back:
        raise CosimError(f"{path}: algorithm.impedance: the implicit master iterates every coupling; impedance "
                         f"coupling is for the explicit masters (auto, jacobi, gauss-seidel)")
    _resolve_fmus(orch)
    _check_parameters(orch, sets)
    _expand_connections(orch)
    _resolve_track(orch)
    _resolve_sources(orch)
    _check_order(orch)
    return orch


def _apply_overrides(raw: dict, path: Path, sets, sources, stop_time, step_size, algorithm, extrapolation,
                     speed) -> None:
    """Apply the run options (:mod:`cosim.options`) to the orchestration's JSON, each checked once;
    a mistake is an :class:`cosim.options.OptionError` naming the option."""
    for s in sets:
        options.SETS.check(s)
        target, value = s.split("=", 1)
        inst, param = target.split(".", 1)
        if not set_parameter(raw, inst, param, parse_value(value)):  # a glob (rail*.lambda) sets each match
            raise options.OptionError(options.SETS, s, f"no instance {inst!r}; instances are "
                                                       f"{', '.join(raw['instances'])}")
    for s in sources:
        options.SOURCES.check(s)
        name, _, value = s.partition("=")
        known = raw.get("sources", {})
        if name not in known:
            raise options.OptionError(options.SOURCES, s, f"no source {name!r}; sources are "
                                                          f"{', '.join(known) or 'none'}")
        try:
            known[name]["value"] = float(value)
        except ValueError:
            raise options.OptionError(options.SOURCES, s, "expected NAME=NUMBER") from None
        if not math.isfinite(known[name]["value"]):
            raise options.OptionError(options.SOURCES, s, "expected NAME=NUMBER, a finite number")
    if speed is not None:
        options.SPEED.check(speed)
        if "track" not in raw:
            raise options.OptionError(options.SPEED, speed, f"{path} has no track (the speed is the track's)")
        raw["track"]["speed"] = float(speed)
    if stop_time is not None:
        raw["stop_time"] = options.STOP_TIME.check(stop_time)
    if step_size is not None:
        raw["step_size"] = options.STEP_SIZE.check(step_size)
    alg = raw.get("algorithm", "auto")
    alg = {"name": alg} if isinstance(alg, str) else dict(alg)
    if algorithm is not None:
        if algorithm not in algorithms.names():
            raise options.OptionError(options.ALGORITHM, algorithm, f"expected one of {', '.join(algorithms.names())}")
        alg["name"] = algorithm
    if extrapolation is not None:
        alg["extrapolation"] = options.EXTRAPOLATION.check(extrapolation)
    raw["algorithm"] = alg


def _log_interval(path: Path, log: dict, start: float, stop: float, h: float, step) -> float | None:
    """The orchestration's log.interval [s], checked against its decimation, run and fixed step."""
    if "interval" not in log:
        return None
    interval = options.LOG_INTERVAL.check(log["interval"], f"{path}: log.interval")
    if "decimation" in log:
        raise CosimError(f"{path}: log: give log.interval or log.decimation, not both")
    _grid.check_count(path, start, stop, interval, key="log.interval")
    if step is None:
        _grid.log_decimation(path, interval, h)
    return float(interval)


def _apply_step_overrides(raw: dict, path: Path, step_size, tolerance, max_step) -> None:
    """--tolerance and --max-step make a run by tolerance (--step-size is then its first step); a
    --step-size alone makes a file's run by tolerance a fixed-step run."""
    if tolerance is not None:
        raw.setdefault("step", {})["tolerance"] = options.TOLERANCE.check(tolerance)
    if max_step is not None:
        raw.setdefault("step", {})["max"] = options.MAX_STEP.check(max_step)
    if step_size is not None:
        if tolerance is None and max_step is None:
            raw.pop("step", None)
        else:
            raw["step"]["initial"] = raw["step_size"]
    if "step_size" not in raw and "step" not in raw:
        raise CosimError(f"{path}: expected step_size (a fixed communication step [s]) or step (a tolerance: "
                         f"{{\"tolerance\": 1e-3}})")


def fmu_path(orch: Orchestration, instance: str) -> Path:
    ref = orch.instances[instance]["fmu"]
    if ref.endswith(".fmu"):
        p = Path(ref)
        return p if p.is_absolute() else (orch.path.parent / p)
    if ref not in fmubuild.BUILTINS:
        raise CosimError(f"{orch.path}: instances.{instance}.fmu: unknown FMU {ref!r}; expected a .fmu file "
                         f"or a built-in FMU ({', '.join(fmubuild.BUILTINS)})")
    return fmubuild.builtin_fmu(ref)


def _resolve_fmus(orch: Orchestration) -> None:
    infos: dict[Path, FmuInfo] = {}
    for name in orch.instances:
        p = fmu_path(orch, name)
        if not p.exists():
            raise CosimError(f"{orch.path}: instances.{name}.fmu: FMU file {p} does not exist")
        if p not in infos:
            try:
                infos[p] = FmuInfo.read(p)
            except CosimError as e:
                raise CosimError(f"{orch.path}: instances.{name}.fmu: {e}") from None
        orch.fmus[name] = infos[p]


_PY_TYPES = {"Real": (int, float), "Integer": (int,), "Enumeration": (int,), "Boolean": (bool,), "String": (str,)}


def _data_file(orch: Orchestration, value: str, prefix: str) -> Path:
    """A file an FMU parameter names, relative to the orchestration's folder: a regular file of at most
    MAX_TEXT bytes (the FMU reads it whole), named by its absolute path for the FMU."""
    from cosim.files import MAX_TEXT

    p = Path(value)
    p = p if p.is_absolute() else orch.path.parent / p
    if not p.is_file():
        raise CosimError(f"{prefix}: {shown(value)} is not a regular file" + (f" ({p})" if p != Path(value) else ""))
    if p.stat().st_size > MAX_TEXT:
        raise CosimError(f"{prefix}: {p} is {p.stat().st_size / 2**20:.0f} MiB, more than the "
                         f"{MAX_TEXT / 2**20:.0f} MiB a data file may have")
    return p.resolve()


def _check_parameters(orch: Orchestration, sets) -> None:
    """Every parameter value against its variable; one set by ``sets`` is named as that option."""
    for inst, spec in orch.instances.items():
        for pname, value in spec.get("parameters", {}).items():
            setting = next((s for s in reversed(sets) if matches(f"{inst}.{pname}", s.split("=", 1)[0])), None)
            if setting is None:
                _check_parameter(orch, inst, pname, value, f"{orch.path}: instances.{inst}.parameters.{pname}")
                continue
            try:
                _check_parameter(orch, inst, pname, value, f"{inst}.{pname}", from_text=True)
            except CosimError as e:
                raise options.OptionError(options.SETS, setting, str(e).removeprefix(f"{inst}.{pname}: ")) from None


def _check_parameter(orch: Orchestration, inst: str, pname: str, value, prefix: str, from_text=False) -> None:
    """One parameter value (``prefix`` starts its error); ``from_text``: given as --set text."""
    info, spec = orch.fmus[inst], orch.instances[inst]
    settable = [n for n, v in info.variables.items() if v.causality in ("parameter", "input")
                and v.variability != "constant"]
    if pname in info.arrays:
        if from_text and isinstance(value, str):
            value = spec["parameters"][pname] = _json_list(prefix, value)
        _check_array(prefix, inst, pname, info, value)
        return
    var = info.variables.get(pname)
    if var is not None and var.causality == "structuralParameter":
        raise CosimError(f"{prefix}: {inst}.{pname} is a structural parameter (it sizes arrays); cosim "
                         f"takes array sizes from the model description and cannot change it")
    if var is not None and var.type not in _PY_TYPES:
        raise CosimError(f"{prefix}: {inst}.{pname} is a {var.fmi_type} variable; cosim sets Real, "
                         f"Integer, Boolean, Enumeration and String values only")
    if pname not in info.variables or pname not in settable:
        raise CosimError(f"{prefix}: {inst!r} has no parameter {pname!r}; its parameters are "
                         f"{', '.join(n for n in settable if info.variables[n].causality == 'parameter')}")
    var = info.variables[pname]
    ok = isinstance(value, _PY_TYPES[var.type]) and not (var.type != "Boolean" and isinstance(value, bool))
    if not ok:
        raise CosimError(f"{prefix}: expected a {var.type} value, got {shown(value)}")
    _check_value(prefix, f"{inst}.{pname}", var, value)
    if pname == "file" and var.type == "String" and value:  # a file the FMU reads (the rig's profile)
        spec["parameters"][pname] = str(_data_file(orch, value, prefix))
    if pname == "network" and spec.get("fmu") == "strut":  # the built-in strut: its expression, read here
        from cosim.fmu_sources.cosim_kernel import network as net

        try:
            net.parse(value)
        except net.NetworkError as e:
            raise CosimError(f"{prefix}: {e}") from None


def _check_value(prefix: str, name: str, var, value) -> None:
    """A value of the variable's type must also fit its FMI type (Int8, UInt16, Float32 …)."""
    if var.type == "Real":
        _check_range(prefix, name, var, float(value))
        if var.fmi_type == "Float32" and abs(float(value)) > FLOAT32_MAX:
            raise CosimError(f"{prefix}: {name} is a Float32; {value:g} is beyond its range (±3.4e38)")
    elif var.type == "Integer":
        lo, hi = INT_RANGE.get(var.fmi_type, INT_RANGE["Integer"])
        lo, hi = max(lo, -EXACT), min(hi, EXACT)
        if not lo <= value <= hi:
            exact = " (cosim carries integers exactly up to 2^53)" if var.fmi_type in ("Int64", "UInt64") else ""
            raise CosimError(f"{prefix}: {name} is {var.fmi_type or 'Integer'}: {value} is outside {lo} to {hi}"
                             f"{exact}")


def _check_array(prefix: str, inst: str, pname: str, info, value) -> None:
    """A whole FMI 3.0 array parameter: as many values as elements (nested lists by row), each of its type."""
    elements = info.arrays[pname]
    first = info.variables[elements[0]]
    if first.causality not in ("parameter", "input") or first.variability == "constant":
        raise CosimError(f"{prefix}: {inst}.{pname} is not a parameter ({first.causality})")
    if first.type not in _PY_TYPES:
        raise CosimError(f"{prefix}: {inst}.{pname} is a {first.fmi_type} array; cosim sets Real, Integer, "
                         f"Boolean, Enumeration and String values only")
    shape = info.shapes[pname]
    flat = flatten(value)
    if _shape(value) not in (shape, (len(elements),)):
        dims = " x ".join(map(str, shape))
        raise CosimError(f"{prefix}: {inst}.{pname} is {dims}: give nested lists of that shape (by row) or "
                         f"{len(elements)} values in a flat list; got {_describe(value)}")
    for name, x in zip(elements, flat):
        if not isinstance(x, _PY_TYPES[first.type]) or (first.type != "Boolean" and isinstance(x, bool)):
            raise CosimError(f"{prefix}: expected {first.type} values for {inst}.{pname}, got {shown(x)} for {name}")
        _check_value(prefix, f"{inst}.{name}", first, x)


def _json_list(prefix: str, text: str) -> list:
    """An array given on the command line: a JSON list."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as e:
        raise CosimError(f"{prefix}: {shown(text)} is not a JSON list ({e.msg} at column {e.colno}); an array is "
                         f"written [1, 2, 3] or [[1, 2], [3, 4]]") from None
    if not isinstance(value, list):
        raise CosimError(f"{prefix}: an array is given as a JSON list, [1, 2, 3] or [[1, 2], [3, 4]]; got {shown(text)}")
    return value


def _shape(value) -> tuple | None:
    """The dimensions of a regular nested list (None when ragged)."""
    if not isinstance(value, list):
        return ()
    inner = {_shape(x) for x in value}
    if len(inner) != 1 or None in inner:
        return None if value else (0,)
    return (len(value), *inner.pop())


def _describe(value) -> str:
    shape = _shape(value)
    if shape is None:
        return "ragged lists"
    return f"{len(flatten(value))} values" if len(shape) <= 1 else " x ".join(map(str, shape))


def _check_range(prefix: str, name: str, var, value: float) -> None:
    """A Real value must be finite and inside the range its modelDescription declares."""
    unit = f" {var.unit}" if var.unit else ""
    what = f" ({var.description})" if var.description else ""
    if not math.isfinite(value):
        raise CosimError(f"{prefix}: {name}{what} must be a finite number, got {value}")
    if var.min is not None and value < var.min:
        raise CosimError(f"{prefix}: {name}{what} is {value:g}{unit}, below its minimum {var.min:g}{unit}")
    if var.max is not None and value > var.max:
        raise CosimError(f"{prefix}: {name}{what} is {value:g}{unit}, above its maximum {var.max:g}{unit}")


def _split(ref: str, orch: Orchestration, where: str) -> tuple[str, str]:
    if "." not in ref:
        raise CosimError(f"{orch.path}: {where}: {ref!r} should be 'instance.variable' or 'instance.port.axis'")
    inst, rest = ref.split(".", 1)
    if inst not in orch.instances:
        raise CosimError(f"{orch.path}: {where}: no instance {inst!r}; instances are {', '.join(orch.instances)}")
    return inst, rest


def _port_members(info: FmuInfo, port: str) -> dict[str, str]:
    """suffix -> causality of the variables ``port.<suffix>`` (one level below the port)."""
    out = {}
    for n, v in info.variables.items():
        if n.startswith(port + ".") and "." not in n[len(port) + 1:]:
            out[n[len(port) + 1:]] = v.causality
    return out


def _port_members_deep(info: FmuInfo, port: str) -> list[str]:
    """``axis.quantity`` of the variables ``port.<axis>.<quantity>`` (two levels below the port)."""
    out = []
    for n in info.variables:
        if n.startswith(port + ".") and n[len(port) + 1:].count(".") == 1:
            out.append(n[len(port) + 1:])
    return out


def _expand_connections(orch: Orchestration) -> None:
    driven = orch.driven_by
    by_port = {}  # force/impedance inputs a port connection drives: elements in parallel at one point add up

    def add(sources, target, where, port=False):
        additive = port and (target.endswith(".F") or is_impedance(target.split(".", 1)[1]))
        if additive and target in by_port:
            by_port[target].sources.extend(sources)
            return
        if target in driven:
            raise CosimError(f"{orch.path}: {where}: input {target!r} is already driven by {driven[target]}; "
                             f"an input takes one connection (give a list in 'from' to sum outputs)")
        driven[target] = where
        orch.connections.append(Connection(list(sources), target, where))
        if additive:
            by_port[target] = orch.connections[-1]

    for i, c in enumerate(orch.raw["connections"]):
        base = f"connections[{i}]"
        srcs = c["from"] if isinstance(c["from"], list) else [c["from"]]
        dst_inst, dst_var = _split(c["to"], orch, f"{base}.to")
        dst_info = orch.fmus[dst_inst]
        if len(srcs) == 1 and not isinstance(c["from"], list):
            s_inst, s_var = _split(srcs[0], orch, f"{base}.from")
            s_info = orch.fmus[s_inst]
            if s_var not in s_info.variables and dst_var not in dst_info.variables:
                _port_connection(orch, base, s_inst, s_var, dst_inst, dst_var, add)
                continue
        v = dst_info.variables.get(dst_var)
        if v is None or v.causality != "input":
            raise CosimError(f"{orch.path}: {base}.to: {c['to']!r} is not an input of {dst_inst!r}; "
                             f"its inputs are {', '.join(dst_info.names('input'))}")
        for j, src in enumerate(srcs):
            w = f"{base}.from" + (f"[{j}]" if isinstance(c["from"], list) else "")
            s_inst, s_var = _split(src, orch, w)
            sv = orch.fmus[s_inst].variables.get(s_var)
            if sv is None or sv.causality != "output":
                outs = orch.fmus[s_inst].names("output")
                hint = " (a whole port connects only to a port)" if sv is None and \
                    _port_members(orch.fmus[s_inst], s_var) else ""
                raise CosimError(f"{orch.path}: {w}: {src!r} is not an output of {s_inst!r}{hint}; "
                                 f"its outputs are {', '.join(outs)}")
        for j, src in enumerate(srcs):
            s_inst, s_var = src.split(".", 1)
            st = orch.fmus[s_inst].variables[s_var].type
            if st != v.type or (len(srcs) > 1 and v.type != "Real"):
                raise CosimError(f"{orch.path}: {base}: type mismatch: {src!r} is {st}, {c['to']!r} is {v.type}"
                                 + (" (sums need Real)" if len(srcs) > 1 else ""))
        add(srcs, c["to"], base)


def _port_connection(orch, base, a_inst, a_port, b_inst, b_port, add):
    a = _port_members(orch.fmus[a_inst], a_port)
    b = _port_members(orch.fmus[b_inst], b_port)
    if not a and not b:  # two ports with several axes each ("ws.cog" to "contact.wheelset"): axis by axis
        axes_a = {n.rsplit(".", 1)[0] for n in _port_members_deep(orch.fmus[a_inst], a_port)}
        axes_b = {n.rsplit(".", 1)[0] for n in _port_members_deep(orch.fmus[b_inst], b_port)}
        common = sorted(axes_a & axes_b)
        if common:
            for ax in common:
                _port_connection(orch, base, a_inst, f"{a_port}.{ax}", b_inst, f"{b_port}.{ax}", add)
            return
    if not a:
        raise CosimError(f"{orch.path}: {base}.from: {a_inst}.{a_port!r} is neither a variable nor a port of "
                         f"{a_inst!r}; its ports are {', '.join(_ports(orch.fmus[a_inst])) or 'none'}")
    if not b:
        raise CosimError(f"{orch.path}: {base}.to: {b_inst}.{b_port!r} is neither a variable nor a port of "
                         f"{b_inst!r}; its ports are {', '.join(_ports(orch.fmus[b_inst])) or 'none'}")
    made = 0
    for q in sorted(set(a) & set(b)):
        if a[q] == "output" and b[q] == "input":
            add([f"{a_inst}.{a_port}.{q}"], f"{b_inst}.{b_port}.{q}", base, port=True)
            made += 1
        elif b[q] == "output" and a[q] == "input":
            add([f"{b_inst}.{b_port}.{q}"], f"{a_inst}.{a_port}.{q}", base, port=True)
            made += 1
    if not made:
        raise CosimError(f"{orch.path}: {base}: ports {a_inst}.{a_port} and {b_inst}.{b_port} have no "
                         f"output/input pair in common")


def _ports(info: FmuInfo) -> list[str]:
    return sorted({n.rsplit(".", 1)[0] for n in info.variables if n.count(".") >= 2})


def _resolve_track(orch: Orchestration) -> None:
    if not orch.track:
        return
    t = orch.track
    for i, item in enumerate(t["inputs"]):
        where = f"track.inputs[{i}].to"
        inst, var = _split(item["to"], orch, where)
        info = orch.fmus[inst]
        col, off = item.get("column", "z"), float(item.get("offset", 0.0))
        if var in info.variables:
            targets = [(var, "x")]
        else:
            members = _port_members(info, var)
            targets = [(f"{var}.{q}", q) for q in ("x", "v") if members.get(q) == "input"]
            if not targets:
                raise CosimError(f"{orch.path}: {where}: {item['to']!r} is neither an input nor a port with "
                                 f".x/.v inputs of {inst!r}; its inputs are {', '.join(info.names('input'))}")
        for name, q in targets:
            full = f"{inst}.{name}"
            v = info.variables[name]
            if v.causality != "input" or v.type != "Real":
                raise CosimError(f"{orch.path}: {where}: {full!r} is not a Real input of {inst!r}; "
                                 f"its inputs are {', '.join(info.names('input'))}")
            if full in orch.driven_by:
                raise CosimError(f"{orch.path}: {where}: input {full!r} is already driven by {orch.driven_by[full]}")
            orch.driven_by[full] = where
            orch.track_inputs.append(TrackInput(full, col, off, q, where))


def _resolve_sources(orch: Orchestration) -> None:
    from cosim.coupling.sources import SourceInput

    for name, spec in orch.raw.get("sources", {}).items():
        where = f"sources.{name}.to"
        inst, var = _split(spec["to"], orch, where)
        v = orch.fmus[inst].variables.get(var)
        if v is None or v.causality != "input" or v.type != "Real":
            raise CosimError(f"{orch.path}: {where}: {spec['to']!r} is not a Real input of {inst!r}; "
                             f"its inputs are {', '.join(orch.fmus[inst].names('input'))}")
        if spec["to"] in orch.driven_by:
            raise CosimError(f"{orch.path}: {where}: input {spec['to']!r} is already driven by "
                             f"{orch.driven_by[spec['to']]}")
        orch.driven_by[spec["to"]] = f"sources.{name}"
        orch.source_inputs.append(SourceInput(name, spec["to"], spec["kind"], float(spec.get("value", 0.0)),
                                              float(spec.get("at", 0.0)), float(spec.get("frequency", 0.0)),
                                              f"sources.{name}"))


def _check_order(orch: Orchestration) -> None:
    if orch.order is None:
        return
    missing = [n for n in orch.instances if n not in orch.order]
    unknown = [n for n in orch.order if n not in orch.instances]
    if unknown or missing or len(set(orch.order)) != len(orch.order):
        raise CosimError(f"{orch.path}: algorithm.order: expected each instance once "
                         f"({', '.join(orch.instances)}); unknown {unknown}, missing {missing}")


def track_file(orch: Orchestration) -> Path | None:
    if not orch.track or "file" not in orch.track:
        return None
    p = Path(orch.track["file"])
    return p if p.is_absolute() else orch.path.parent / p
