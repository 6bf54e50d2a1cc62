"""One run: load the orchestration, read the track, instantiate the FMUs, make the master, log to MCAP, run."""
from __future__ import annotations

import json
import math
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import cosim
from cosim import orchestration as _orch
from cosim import tracks as _track
from cosim import options as _options
from cosim.errors import CosimError, RunInterrupted, SimulationStopped
from cosim.files import check_not_cache, same_file
from cosim.fmi import open_instance
from cosim.fmi.instance import FmuInstance
from cosim.logs import McapLog
from cosim.logs.writer import check_room
from cosim.coupling.plan import Plan
from cosim.coupling.sources import ExternalInputs, TimeSource
from cosim.execution import Execution, LogObserver, ProgressObserver, RunStats, StopFlag, plan_of
from cosim.execution.execution import ENDED_BY_FMU
from cosim.execution.system import log_groups


@dataclass
class RunResult:
    orchestration: _orch.Orchestration
    stats: RunStats
    log_path: Path | None
    error: str | None = None


def _versions() -> dict:
    import fmpy
    import mcap
    import pythonfmu
    import scipy

    return {"cosim": cosim.__version__, "python": platform.python_version(), "fmpy": fmpy.__version__,
            "pythonfmu": pythonfmu.__version__, "mcap": getattr(mcap, "__version__", "?"),
            "numpy": np.__version__, "scipy": scipy.__version__}


def effective_parameters(orch: _orch.Orchestration, instance: str) -> dict:
    """Every parameter of an instance as the run used it: the FMU's start values, overridden
    by the orchestration and --set (so a log says everything that defines the run)."""
    conv = {"Real": float, "Integer": int, "Enumeration": int, "String": str,
            "Boolean": lambda v: v if isinstance(v, bool) else str(v).lower() in ("true", "1")}
    out = {n: conv[v.type](v.start) for n, v in orch.fmus[instance].variables.items()
           if v.causality == "parameter" and v.start is not None and v.type in conv}
    out.update(orch.scalar_parameters(instance))
    return out


@dataclass
class RunOptions:
    """What a run changes of its orchestration, and where it logs: one field per run option of
    :mod:`cosim.options` (where each is defined, with its flag, type, unit and help), and progress."""

    sets: list[str] = field(default_factory=list)  # "instance.parameter=value" (instance globs allowed)
    sources: list[str] = field(default_factory=list)  # "NAME=VALUE" for the orchestration's sources
    stop_time: float | None = None  # [s]
    step_size: float | None = None  # [s] a fixed step (with a tolerance: the first step)
    tolerance: float | None = None  # run by tolerance (cosim.execution.stepcontrol)
    max_step: float | None = None  # [s] the largest step of a run by tolerance
    log_interval: float | None = None  # [s] log a point every this long (default: every step)
    algorithm: str | None = None  # a registered algorithm (cosim.execution.algorithms)
    extrapolation: int | None = None  # 0, 1, 2
    speed: float | None = None  # the track's forward speed [m/s]
    output: str | Path | None = None  # the MCAP log (default out/<orchestration>.mcap)
    log: bool = True
    epoch: float | None = None  # the log's time zero [s since 1970 UTC]; default: when the run starts
    live: tuple[str, int] | None = None  # (host, port): serve the run to Foxglove while it is logged
    progress: object = None  # called with the simulated time t [s] now and then (cosim.progress.RunLine)

    @staticmethod
    def fields() -> list[str]:
        """The run options a command line sets (``live`` is made of --live, --host and --port)."""
        return [o.name for o in _options.RUN if o is not _options.LIVE]

    def overrides(self) -> dict:
        """What :func:`cosim.orchestration.load` changes of the orchestration, as its keywords."""
        return {o.name: (list(getattr(self, o.name)) if o.repeated else getattr(self, o.name))
                for o in _options.OVERRIDES}


def simulate(orchestration, options: RunOptions | None = None, **fields) -> RunResult:
    """Run an orchestration (a path to JSON or SSP, or a loaded :class:`Orchestration`).

    ``options`` (or its fields as keywords: ``simulate(path, output="out/a.mcap", sets=["strut.b=10"])``)
    say what changes and where the log goes.  Returns a :class:`RunResult`; raises
    :class:`CosimError` for bad input.  When the run stops early (non-finite signal, FMU failure,
    SIGINT or SIGTERM) the log is finished, marked incomplete and readable, and the
    :class:`SimulationStopped` (:class:`RunInterrupted`) error is raised after it.  A run that
    fails before its first step leaves an existing log untouched.
    """
    opts = options if options is not None else RunOptions(**fields)
    if opts.live is not None and not opts.log:
        raise _options.OptionError(_options.LIVE, opts.live, "serves the log as it is written, and this run writes "
                                                             "none (log off): leave one of them out")
    orch = load(orchestration, opts)
    if hasattr(opts.progress, "begin"):
        opts.progress.begin(orch.start_time, orch.stop_time)
    out = log_target(orch, opts.output) if opts.log else None
    external = ExternalInputs(track_source(orch), TimeSource(orch.source_inputs))
    plan = plan_of(orch, external, opts.log)
    if out is not None:
        check_room(out, log_points(orch), len(plan.logged))
    instances: dict[str, FmuInstance] = {}
    logger = execution = None
    with _StopOnSignals() as stop:
        try:
            instances.update(instantiate(orch))
            execution = Execution(orch, instances, external, plan, stop=stop)  # refuses before any log exists
            if out is not None:
                logger = open_log(orch, plan, external, out, opts.epoch, opts.live)
                execution.add_observer(LogObserver(logger, orch.decimation, orch.log_interval, orch.path))
            if opts.progress is not None:
                execution.add_observer(ProgressObserver(opts.progress))
            return RunResult(orch, _run(execution, logger, opts.progress), out)
        except SimulationStopped as e:
            if logger is None:
                raise
            raise _naming_log(e, logger, _finish_failed(logger, e)) from None
        except OSError as e:  # the log could not be written (full disk, quota, a vanished folder)
            if logger is None:
                raise
            logger.abandon()
            t = execution.t if execution is not None else orch.start_time
            raise CosimError(f"{logger.path}: writing the log failed at t = {t:.6g} s: {e.strerror or e}; "
                             f"what was written is kept in {logger.partial} ('cosim recover' makes it "
                             f"whole)") from None
        except BaseException as e:
            if logger is not None:
                _finish_failed(logger, e)
            raise
        finally:
            for fmu in instances.values():
                fmu.terminate()


HANDLE_SIGNALS = True  # False in a process whose parent stops it (a critical-speed trial)


class _StopOnSignals:
    """SIGINT and SIGTERM ask the master to stop after the current step (a second one stops at
    once); installed only in the main thread (and with HANDLE_SIGNALS), the previous handlers
    restored after the run."""

    def __enter__(self):
        import signal
        import threading

        self.flag, self.saved = StopFlag(), {}
        if HANDLE_SIGNALS and threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self.saved[sig] = signal.signal(sig, self._handler)
        return self.flag

    def _handler(self, signum, frame):
        import signal

        if self.flag.name is not None and self.flag.name != ENDED_BY_FMU:
            raise KeyboardInterrupt
        self.flag.name = signal.Signals(signum).name

    def __exit__(self, *exc):
        import signal

        for sig, handler in self.saved.items():
            signal.signal(sig, handler)
        return False


def log_points(orch: _orch.Orchestration) -> float:
    """The messages the run's log holds: exactly with fixed steps, at least with steps by tolerance."""
    span = orch.stop_time - orch.start_time
    if orch.log_interval:
        return math.floor(span / orch.log_interval + 1e-9) + 2
    h = orch.step.max if orch.step is not None else orch.step_size
    return math.ceil(span / h) / orch.decimation + 1


def log_target(orch: _orch.Orchestration, output) -> Path:
    """The log file of the run, checked not to be one of its inputs or a folder."""
    out = Path(output) if output else Path("out") / f"{orch.path.stem}.mcap"
    if not output and out.is_file():  # not asked for: only a cosim log there is replaced
        from cosim.logs import stream

        try:
            stream(out)
        except CosimError:
            raise CosimError(f"{out}: the default log of this run exists and is not a cosim log; move it away or "
                             f"give -o") from None
    if out.is_dir():
        raise _options.OptionError(_options.OUTPUT, str(out), "is a folder; expected the name of an MCAP log file")
    inputs = {orch.path: "the orchestration"}
    inputs.update({info.path: f"the FMU of {name}" for name, info in orch.fmus.items()})
    tfile = _orch.track_file(orch) if orch.track else None
    if tfile is not None:
        inputs[Path(tfile)] = "the track file"
    for name, spec in orch.instances.items():  # files the FMUs read (the rig's profile)
        value = spec.get("parameters", {}).get("file")
        if isinstance(value, str) and value:
            inputs[Path(value)] = f"the data file of {name}"
    if out.exists() and not out.is_file():
        raise _options.OptionError(_options.OUTPUT, str(out), "is not a regular file (a device, pipe or socket); "
                                                              "the log must go to a regular file")
    for p, what in inputs.items():
        if same_file(out, Path(p)):
            raise _options.OptionError(_options.OUTPUT, str(out), f"is {what} of this run; the log must go to "
                                                                  f"another file")
    check_not_cache(out)
    return out


def _finish_failed(logger: McapLog, e: BaseException) -> bool:
    """Close the log of a run that did not finish, marked incomplete; a run that stopped before
    its first step over an existing log of the same name is discarded instead, so that the old
    log stays as it was.  Returns whether the log was kept."""
    early = logger.count <= 1 and not isinstance(e, (RunInterrupted, KeyboardInterrupt))
    if early and logger.path.exists():
        logger.discard()
        return False
    if isinstance(e, RunInterrupted):
        why = f"interrupted by {e.signal_name}"
    elif isinstance(e, KeyboardInterrupt):
        why = "interrupted"
    elif isinstance(e, CosimError):
        why = f"stopped: {e}"
    else:
        why = f"aborted: {type(e).__name__}: {e}"
    try:
        logger.close(complete=False, reason=why)
    except CosimError:
        return False  # the partial file is kept; the original error is the one to report
    return True


def _naming_log(e: SimulationStopped, logger: McapLog, kept: bool) -> SimulationStopped:
    """The error again, saying where the log is (or that the old one was left as it was)."""
    where = f"log: {logger.path}, marked incomplete" if kept and logger.path == logger.target else \
        f"log: {logger.path}, marked incomplete; {logger.target} was left as it was" if kept else \
        f"nothing was logged; {logger.path} was left as it was"
    again = type(e)(f"{e} ({where})")
    if isinstance(e, RunInterrupted):
        again.signal_name = e.signal_name
    again.energy_warnings = getattr(e, "energy_warnings", [])  # what the energy monitor flagged first
    return again


def load(orchestration, opts: RunOptions) -> _orch.Orchestration:
    """The orchestration with the run's overrides applied (an SSP archive runs like the JSON it holds)."""
    if isinstance(orchestration, _orch.Orchestration):
        return orchestration
    loader = _orch.load
    if str(orchestration).endswith(".ssp"):
        from cosim import ssp

        loader = ssp.load
    return loader(orchestration, **opts.overrides())


def track_source(orch: _orch.Orchestration) -> _track.TrackSource | None:
    """The track read and checked to cover the run, or None without a track."""
    if not orch.track:
        return None
    tpath = _orch.track_file(orch)
    if tpath is None:
        tr = _track.Track.perfect()
    else:
        try:
            tr = _track.read(tpath)
        except CosimError as e:
            raise CosimError(f"{orch.path}: track.file: {e}") from None
    source = _track.TrackSource(tr, orch.track["speed"], orch.track.get("start_distance", 0.0),
                                orch.track_inputs, orch.track.get("rail_spacing", 1.5))
    source.check_covers(orch.start_time, orch.stop_time, f"{orch.path}: track")
    return source


def instantiate(orch: _orch.Orchestration) -> dict[str, FmuInstance]:
    """Every instance instantiated, its parameters set, and initialised (all in initialisation mode at once)."""
    instances: dict[str, FmuInstance] = {}
    try:
        for name in orch.instances:
            fmu = open_instance(name, orch.fmus[name])
            fmu.instantiate()
            instances[name] = fmu
            for pname, value in orch.parameters(name).items():
                fmu.set_parameter(pname, value)
            fmu.setup(orch.start_time, orch.stop_time)
        for fmu in instances.values():
            fmu.enter_initialization()
        for fmu in instances.values():
            fmu.exit_initialization()
    except BaseException:
        for fmu in instances.values():
            fmu.abandon()
        raise
    return instances


def open_log(orch: _orch.Orchestration, plan: Plan, external, output, epoch: float | None = None,
             live: tuple[str, int] | None = None) -> McapLog:
    """The MCAP log of the run: its signals, metadata (versions, parameters, algorithm) and attachments;
    ``live``: (host, port) to serve it to Foxglove while it is written (started first: a busy port
    leaves no log)."""
    out = Path(output) if output else Path("out") / f"{orch.path.stem}.mcap"
    source = external.track_source
    attachments = {f"orchestration/{orch.path.name}": json.dumps(orch.raw, indent=2).encode()}
    if source is not None and not source.track.ideal:
        attachments[f"track/{source.track.path.name}"] = source.track.path.read_bytes()
    seen = set()
    for info in orch.fmus.values():
        if info.path not in seen:
            seen.add(info.path)
            attachments[f"fmu/{info.path.stem}/modelDescription.xml"] = info.model_description_xml
    meta = {"versions": _versions(),
            "orchestration": str(orch.path),
            "description": orch.description,
            "fmus": {n: {"file": str(i.path), "guid": i.guid, "model": i.model_name} for n, i in orch.fmus.items()},
            "parameters": {n: effective_parameters(orch, n) for n in orch.instances},
            "algorithm": {"name": orch.algorithm, "extrapolation": orch.extrapolation,
                          "step_size": orch.step_size, "order": plan.schedule.gs_order,
                          "torn_inputs": plan.schedule.torn},
            "seeds": (source.track.metadata.get("generator", "") if source else ""),
            "sources": orch.raw.get("sources", {}),
            "track": ({"file": str(source.track.path), "speed": source.speed} if source else {})}
    epoch_ns = time.time_ns() if epoch is None else int(round(epoch * 1e9))
    if epoch_ns + round(orch.start_time * 1e9) < 0:  # MCAP log times are unsigned
        raise _options.OptionError(_options.EPOCH, epoch, f"the run starts at {orch.start_time:g} s, before 1970 "
                                                          f"with this epoch; give a later epoch")
    if epoch_ns + round(orch.stop_time * 1e9) >= 2**64:  # (the same: unsigned 64-bit ns)
        raise CosimError(f"--stop-time {orch.stop_time:g} s after the epoch {epoch_ns / 1e9:.0f} s ends after 2554, "
                         f"beyond an MCAP log's time (unsigned ns since 1970); give a shorter run or earlier --epoch")
    meta["epoch_ns"] = str(epoch_ns)
    view = _live_view(log_groups(plan), *live) if live is not None else None
    try:
        return McapLog(out, log_groups(plan), meta, attachments, epoch_ns=epoch_ns, live=view)
    except BaseException:
        if view is not None:
            view.close()
        raise


def _live_view(groups: dict, host: str, port: int):
    from cosim.logs.live import LiveView, announce
    from cosim.logs.writer import ros2msg_schema

    view = LiveView("cosim_msgs/msg/Step", ros2msg_schema(groups)[0],
                    [f"{i}.{n}" for i, ns in groups.items() for n in ns], host, port)
    announce(view)
    return view


def _run(execution: Execution, logger: McapLog | None, progress=None) -> RunStats:
    """Step to the end; finish the log with the run's statistics."""
    try:
        stats = execution.run()
    finally:
        if progress is not None and hasattr(progress, "close"):
            progress.close()
    if logger is not None:
        logger.add_metadata("run", {"steps": stats.steps, "wall_time_s": stats.wall_time,
                                    "max_loop_residual": stats.max_loop_residual,
                                    "coupling_energy": json.dumps(stats.energy[:20]),
                                    **({"step_control": json.dumps(step_control(stats))}
                                       if stats.tolerance is not None else {})})
        logger.close(reason=f"ended early: {stats.ended}" if stats.ended else "finished")
    return stats


def step_control(s: RunStats) -> dict:
    """What the step controller did, for --json and the log's metadata."""
    return {"tolerance": s.tolerance, "steps": s.steps, "rejected": s.rejected, "h_min_s": s.h_min,
            "h_max_s": s.h_max, "max_error": s.max_error,
            "mean_error": s.error_sum / s.sim_time if s.sim_time > 0 else 0.0,
            "limiting_inputs": dict(sorted(s.worst.items(), key=lambda kv: -kv[1])[:5]),
            "no_rollback": s.no_rollback or None}

