"""The ``cosim`` command line.  A user's mistake prints one line and exits 2."""
from __future__ import annotations

import argparse
import contextlib
import itertools
import json
import math
import os
import sys
from pathlib import Path

from cosim import options
from cosim.errors import CosimError, SimulationStopped, shown as _shown
from cosim.files import same_file, write_text


def _cmd_build(args) -> int:
    from cosim.fmi import build as fmubuild

    paths = fmubuild.build(args.names or None) if args.force else \
        {n: fmubuild.builtin_fmu(n) for n in (args.names or fmubuild.BUILTINS)}
    for n, p in paths.items():
        print(f"{n:8s} {p}")
    return 0


def _run_options(args, names) -> dict:
    """The run options (:mod:`cosim.options`) a subcommand's parser has, as keywords."""
    out = {}
    for name in names:
        if hasattr(args, name):
            value = getattr(args, name)
            out[name] = (value or []) if name in ("sets", "sources") else value
    return out


def _cmd_run(args) -> int:
    from cosim.progress import RunLine, on_terminal
    from cosim.review.summary import summary
    from cosim.run import RunOptions, simulate, step_control

    opts = RunOptions(**_run_options(args, RunOptions.fields()),
                      live=(args.host, args.port) if args.live else None)
    if not (args.quiet or args.json) and on_terminal():
        opts.progress = RunLine(f"{Path(args.orchestration).name}: ")
    result = simulate(args.orchestration, opts)
    if args.json:
        s = result.stats
        print(json.dumps({"log": str(result.log_path) if result.log_path else None, "steps": s.steps,
                          "wall_time_s": s.wall_time, "us_per_step": s.us_per_step,
                          "real_time_factor": s.real_time_factor, "torn_inputs": s.torn,
                          "max_loop_residual": s.max_loop_residual, "ended": s.ended or None,
                          "step_control": step_control(s) if s.tolerance is not None else None}, indent=2))
    elif not args.quiet:
        print(summary(result))
    return 0


def _cmd_export_ssp(args) -> int:
    from cosim import ssp

    out = ssp.export(args.orchestration, args.output,
                     **_run_options(args, ("sets", "stop_time", "step_size", "algorithm", "extrapolation", "sources")))
    print(f"wrote {out}")
    return 0


def _cmd_track(args) -> int:
    from cosim import tracks as track

    gen = {"kind": args.kind}
    if args.kind == "iso8608" and not args.n_min < args.n_max:
        raise CosimError(f"track iso8608: --n-min {args.n_min:g} must be below --n-max {args.n_max:g} cycle/m")
    if args.kind in ("fra", "german") and not args.min_wavelength < args.max_wavelength:
        raise CosimError(f"track {args.kind}: --min-wavelength {args.min_wavelength:g} must be below "
                         f"--max-wavelength {args.max_wavelength:g} m")
    if args.duration is not None and args.kind not in ("iso8608", "fra", "german"):
        raise CosimError(f"track {args.kind} --duration: only the random tracks (iso8608, fra, german) take a "
                         f"duration; give --length")
    if args.kind in ("step", "bump") and not 0.0 <= args.at <= args.length:
        raise CosimError(f"track {args.kind} --at {args.at:g}: expected a position on the track, 0–{args.length:g} m "
                         f"(--length)")
    if args.kind == "step" and args.ds is not None:
        raise CosimError("track step --ds: a step track holds its two heights exactly, it has no sample spacing")
    ds = {} if args.ds is None else {"ds": args.ds}
    args.ds = args.ds or 0.05
    if args.kind == "step":
        tr = track.step(args.height, args.at, args.length)
        gen.update(height=args.height, at=args.at, length=args.length)
    elif args.kind == "bump":
        tr = track.bump(args.height, args.width, args.at, args.length, **ds)
        gen.update(height=args.height, width=args.width, at=args.at, length=args.length)
    elif args.kind == "sine":
        tr = track.sine(args.amplitude, args.wavelength, args.length, **ds)
        gen.update(amplitude=args.amplitude, wavelength=args.wavelength, length=args.length)
    elif args.kind in ("fra", "german"):
        from cosim.tracks import rail as rail_track

        level = args.level or ("6" if args.kind == "fra" else "low")
        length = args.length if args.duration is None else args.speed * args.duration + 1.0
        wl = (args.min_wavelength, args.max_wavelength)
        tr = rail_track.irregular(args.kind, level, length, args.ds, wl, args.seed, args.curvature, args.cant)
        gen.update(level=level, length=length, ds=args.ds, wavelengths=list(wl), seed=args.seed,
                   curvature=args.curvature, cant=args.cant)
    elif args.kind == "curve":
        from cosim.tracks import rail as rail_track

        tr = rail_track.curve_transition(args.radius, args.cant, args.transition, args.lead, args.curve_length,
                                         direction=args.direction, **ds)
        gen.update(radius=args.radius, cant=args.cant, transition=args.transition, lead=args.lead,
                   curve=args.curve_length, direction=args.direction)
    elif args.kind == "kink":
        from cosim.tracks import rail as rail_track

        tr = rail_track.lateral_kink(args.radius, args.cant, args.amplitude, args.span, args.at, args.length,
                                     direction=args.direction, **ds)
        gen.update(radius=args.radius, cant=args.cant, amplitude=args.amplitude, span=args.span, at=args.at,
                   length=args.length, direction=args.direction)
    else:
        length = args.length
        if args.duration is not None:
            length = args.speed * args.duration + 1.0
        tr = track.iso8608(args.road_class, args.G, length, args.ds, args.n_min, args.n_max, args.waviness,
                           args.seed)
        gen.update({"class": None if args.G else args.road_class, "G": args.G, "length": length, "ds": args.ds,
                    "n_min": args.n_min, "n_max": args.n_max, "waviness": args.waviness, "seed": args.seed})
    if args.kind in ("bump", "sine", "curve", "kink"):
        gen.update(ds)
    desc = args.description or f"{args.kind} track generated by cosim track"
    path = tr.write(args.output, desc, gen)
    print(f"wrote {path}: {len(tr.distance)} rows, {tr.length:g} m")
    return 0


def _cmd_vehicle(args) -> int:
    from cosim import schema
    from cosim.files import check_target
    from cosim.tracks import track as tracks
    from cosim.vehicles import rail as vehicles

    if args.kind == "train":
        from cosim.vehicles import designs_002

        if args.design and args.layout:
            raise CosimError("--layout and --design: give one of them")
        layout = designs_002.read_design(args.design) if args.design else (args.layout or "S1")
        orch = vehicles.train_002(args.cars, layout, args.speed or 80.0, args.track,
                                  vertical_step=args.vertical_step or 0.0)
    elif args.kind == "four-axle":
        orch = vehicles.four_axle_003(args.layout or "S1", args.conicity, args.speed or 33.5, args.track)
    else:
        orch = vehicles.restrained_wheelset(args.speed or 60.0)
    if args.stop_time:
        orch["stop_time"] = args.stop_time
        orch["track"].pop("run_length", None)
    inputs = [(args.design, "the design file read")] if getattr(args, "design", None) else []
    if getattr(args, "track", None):  # named relative to the output: the run reads it from there
        ref = Path(args.track)
        inputs.append((ref if ref.is_absolute() else Path(args.output).parent / ref, "the --track file"))
    check_target(args.output, inputs, "orchestration")
    if getattr(args, "track", None):
        tracks.read(inputs[-1][0])  # a track the run could not read is said now, not at the run
    schema.check(orch, "orchestration", f"cosim vehicle {args.kind} (from its options)")
    out = write_text(args.output, json.dumps(orch, indent=2) + "\n", inputs, "orchestration")
    print(f"wrote {out}: {len(orch['instances'])} FMU instances, {len(orch['connections'])} connections")
    return 0


def _cmd_design(args) -> int:
    from cosim.control import orchestrate

    weights = (args.tyre_weight, args.working_space_weight)
    gains, params = orchestrate.design(args.orchestration, args.output, args.controller, args.sprung,
                                       args.unsprung, args.tyre, args.strut, weights)
    print(f"wrote {args.output}: {params.get('law', 'lq')} gains for {args.controller}")
    for n, v in zip(gains.names, gains.values):
        print(f"  {n:5s} {v:12.1f}")
    poles = ", ".join(f"{p.real:.2f}{p.imag:+.2f}j" for p in gains.poles)
    print(f"  closed-loop poles [1/s]: {poles}")
    return 0


def _cmd_synthesize(args) -> int:
    from cosim import synthesis as syn

    what = "Z_e(s)" if args.electrical else "Y(s)"
    if args.output and not args.into:
        raise CosimError("synthesize -o: the output is the orchestration --into ORCH gets the network in; give "
                         "--into, or leave out -o to print the network")
    if (args.function is None) == (args.from_log is None):
        raise CosimError("synthesize: give a function 'N / D' or --from-log RIG.mcap (one of them)")
    if args.from_log:
        if args.electrical:
            raise CosimError("--from-log fits a strut's mechanical admittance; leave out --electrical")
        args.function = _fitted_admittance(args)
        if not args.json:
            print(f"fitted Y(s) = {args.function}  (F/v [N.s/m], order {args.order}, from {args.from_log})")
    try:
        f = syn.parse_rational(args.function)
        if args.electrical:
            real = syn.synthesize(f, args.method)
            network, values = syn.to_netlist(real.tree), None
        else:
            try:  # checked as given, so that a refusal speaks of Y's own poles and zeros
                syn.check_positive_real(f)
            except syn.NotPositiveReal as e:
                raise ValueError(str(e).replace("Z(", "Y(").replace("1/Z", "1/Y")) from None
            network, values, real = syn.synthesize_admittance_mechanical(f, args.method)
    except ValueError as e:  # NotPositiveReal included: one line naming where it fails
        raise CosimError(f"synthesize {what} = {_shown(args.function)}: {e}") from None
    if args.json:
        print(json.dumps({"function": args.function, "kind": "electrical" if args.electrical else "mechanical",
                          "method": real.method, "elements": real.elements, "network": network,
                          "values": values, "notes": real.notes}, indent=2))
    else:
        print(syn.describe(real))
        if values is not None:
            print(f"strut: network = {network!r}; " + ", ".join(f"{n} = {v:.6g}" for n, v in values.items()))
    if args.into:
        from cosim.synthesis import orchestrate

        if not args.output:
            raise CosimError("--into needs -o OUT.json (the orchestration with the network)")
        read = [(args.from_log, "the --from-log log")] if args.from_log else []
        done = orchestrate.write_into(args.into, args.output, args.instance or
                                      ("mechatronic" if args.electrical else "strut"), network, values, read)
        print(f"wrote {args.output}: {done}")
    return 0


def _fitted_admittance(args) -> str:
    """Y(s) fitted to a rig log's F/x, as 'N / D' text."""
    from cosim.review import analysis, identify

    f, H, _, _ = identify.measured(args.from_log, args.displacement, args.force)
    if len(f) < 2 * args.order + 2:
        raise CosimError(f"{args.from_log}: {len(f)} frequencies with content; an order-{args.order} fit needs "
                         f"{2 * args.order + 2}")
    num, den = analysis.fit_admittance(f, H, args.order)
    return " ".join(f"{v + 0.0:.8g}" for v in num) + " / " + " ".join(f"{v + 0.0:.8g}" for v in den)


def _cmd_layout(args) -> int:
    from cosim.review import layout

    out, n = layout.write(args.source, args.output)
    print(f"wrote {out}: a Foxglove layout with {n} plots (Foxglove: Layouts, Import from file)")
    return 0


def _cmd_critical_speed(args) -> int:
    from cosim.studies import critical_speed as cs

    import time

    start, count = time.perf_counter(), [0]

    def progress(tr):
        count[0] += 1
        if not args.json and not args.quiet:
            wall = time.perf_counter() - start
            print(f"  V {tr.speed:9.3f} m/s  decay rate {tr.sigma:+9.4f} 1/s  (trial {count[0]}, "
                  f"{wall:.0f} s elapsed)" + (f"  numerical failure: {tr.numerical}" if tr.numerical else ""),
                  file=sys.stderr, flush=True)

    res = cs.search(args.orchestration, args.min, args.max, points=args.points, bracket=args.bracket,
                    tolerance=args.tolerance, max_step=args.max_step,
                    workers=args.workers or cs.default_workers(), sets=args.sets or [], disturbance=args.disturb,
                    signals=args.signal, stop_time=args.stop_time, step_size=args.step_size, progress=progress)
    print(json.dumps(res.to_dict(), indent=2) if args.json else cs.format_result(res))
    return 0


def _cmd_review(args) -> int:
    from cosim.review import tables as review

    print(review.review(args.log, as_json=args.json, signals=args.signals, j1_signal=args.j1))
    return 0


def _cmd_export(args) -> int:
    from cosim.review import export

    if not args.csv and not args.parquet:
        raise CosimError("export: give --csv FILE and/or --parquet FILE")
    if args.csv and args.parquet and (Path(args.csv).resolve() == Path(args.parquet).resolve()
                                      or same_file(Path(args.csv), Path(args.parquet))):
        raise CosimError(f"export: --csv and --parquet both name {args.parquet}; give each its own file")
    if args.start is not None and args.end is not None and args.end <= args.start:
        raise CosimError(f"export: --end {args.end:g} s is not after --start {args.start:g} s")
    t_range = (args.start, args.end) if args.start is not None or args.end is not None else None
    for out, fn in ((args.csv, export.export_csv), (args.parquet, export.export_parquet)):
        if out:
            n = fn(args.log, out, signals=args.signals, t_range=t_range)
            print(f"wrote {out}: {n} rows")
    return 0


def _metric_rows(logs, specs) -> list[dict]:
    """The metric table of the logs, read one at a time."""
    from cosim.logs.reader import check_count
    from cosim.review import logmetrics, plot

    check_count(logs, logmetrics.MAX_TABLED, "tabled together")
    logs_, units = itertools.tee((d, u) for _, d, u in plot.iter_runs(logs, logmetrics.needed_signals(specs)))
    return logmetrics.table((d for d, _ in logs_), specs, (u for _, u in units))  # in step: one log held


def _cmd_metrics(args) -> int:
    from cosim.review import logmetrics

    rows = _metric_rows(args.logs, args.metrics)
    for r in rows:
        r["run"] = str(args.logs[r["run"]])
    print(logmetrics.format_table(rows, "json" if args.json else "csv" if args.csv
                                  else "markdown" if args.markdown else "table"))
    return 0


def _cmd_plot(args) -> int:
    from cosim.review import plot

    t_range = (args.start, args.end) if args.start is not None or args.end is not None else None
    out = plot.plot(args.logs, args.signals, kind=args.kind, out=args.output, t_range=t_range, segment=args.segment)
    print(f"wrote {out}")
    return 0


def _cmd_report(args) -> int:
    from cosim.review import report

    out = report.report(args.logs, args.output, signals=args.signals, metric_specs=args.metrics)
    print(f"wrote {out}")
    return 0


def _cmd_modes(args) -> int:
    from cosim.review import tables as review

    print(review.modes(args.log, args.signals, start=args.start, as_json=args.json, levels=args.levels))
    return 0


def _cmd_identify(args) -> int:
    from cosim.review import identify

    from cosim.files import free_name

    # asked for, the plot is written there; by default beside the log, never over a file already there
    plot = args.plot or free_name(Path(str(Path(args.log).with_suffix("")) + "_bode.png"))
    res = identify.identify(args.log, args.displacement, args.force, args.strut, fit=args.fit,
                            band=tuple(args.band) if args.band else None, segment=args.segment, plot=plot,
                            admittance=args.admittance)
    print(json.dumps(res, indent=2) if args.json else identify.format_table(res))
    return 0


def _cmd_compare(args) -> int:
    from cosim.review import tables as review

    rows, _ = review.compare(args.logs, signals=args.signals)
    style = "json" if args.json else "csv" if args.csv else "markdown" if args.markdown else "table"
    if not args.metrics:
        print(review.format_compare(rows, style))
        return 0
    from cosim.review import logmetrics

    mrows = _metric_rows(args.logs, args.metrics)
    for r in mrows:
        r["run"] = str(args.logs[r["run"]])
    if style == "json":
        print(json.dumps({"signals": rows, "metrics": mrows}, indent=2))
    else:
        print(review.format_compare(rows, style) + "\n\n" + logmetrics.format_table(mrows, style))
    return 0


def _cmd_recover(args) -> int:
    from cosim.logs import recover

    res = recover.recover(args.log, args.output)
    print(recover.format_result(res))
    return 0


def _cmd_flagship(args) -> int:
    from cosim.review import flagship

    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise CosimError(f"--out {args.out}: is a file; expected the folder the flagship's logs go to")
    print(flagship.flagship(Path(args.out), Path(args.orchestrations)))
    return 0


def _cmd_batch(args) -> int:
    from cosim.studies import batch

    b = batch.load(args.batch, _step_set(args))
    if args.dry_run:
        for r in b.runs:
            print(f"{r.index:4d}  {r.key}  {r.case or '-'}  seed={r.seed}  {json.dumps(r.values)}")
        print(f"{len(b.runs)} runs")
        return 0
    with _scheduler(args) as scheduler:
        res = batch.run(b, out_dir=args.out, workers=args.workers, scheduler=scheduler, retries=args.retries,
                        progress=not args.no_progress)
    print(batch.format_summary(res, b.value_keys, b.metric_names))
    if res.best:
        print(f"\nbest {b.best['over']} per case (also in {res.out_dir / 'best.csv'}):\n{res.best}")
    return 1 if res.failed else 0


@contextlib.contextmanager
def _scheduler(args):
    """The Dask client of --scheduler, connected before the study makes its folder (None: local)."""
    if not args.scheduler:
        yield None
        return
    from cosim.studies.runners import connect

    client = connect(args.scheduler)
    try:
        yield client
    finally:
        client.close()


def _step_set(args) -> dict:
    """--tolerance, --max-step of batch and optimize: every run by tolerance (the orchestration's step)."""
    return {k: v for k, v in (("step.tolerance", args.tolerance), ("step.max", args.max_step)) if v is not None}


def _cmd_optimize(args) -> int:
    from cosim.studies import optimize

    spec = optimize.load(args.opt, _step_set(args))
    with _scheduler(args) as scheduler:
        res = optimize.run(spec, out_dir=args.out, workers=args.workers, scheduler=scheduler,
                           progress=not args.no_progress, output=args.output)
    print(optimize.format_result(res))
    return 0 if res.feasible else 1


class _Help(argparse.ArgumentDefaultsHelpFormatter):
    """Option help with the default where there is one to show: not for a switch, an option without a
    default, or a help text that already says its default."""

    def _get_help_string(self, action):
        text = action.help or ""
        if action.default in (None, False, True, argparse.SUPPRESS) or action.nargs == 0 or "default" in text:
            return text
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    """Usage mistakes in one line, like every other user error; option help shows the defaults."""

    def __init__(self, *a, **kw):
        kw.setdefault("formatter_class", _Help)
        super().__init__(*a, **kw)

    def error(self, message):
        print(f"{self.prog}: error: {message} (see {self.prog} --help)", file=sys.stderr)
        raise SystemExit(2)


def _number(kind=float, low: float = 0.0, inclusive: bool = False, high: float = math.inf):
    """An argparse type: a finite ``kind`` above ``low`` (or at least ``low`` when inclusive; any
    finite number for low = -inf) and at most ``high``."""
    def parse(text: str):
        import math

        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {'an integer' if kind is int else 'a number'}, "
                                             f"got {text!r}") from None
        if not math.isfinite(v) or v < low or (v == low and not inclusive):
            raise argparse.ArgumentTypeError("expected a finite number" + (
                f" {'>=' if inclusive else '>'} {low:g}" if math.isfinite(low) else "") + f", got {text}")
        if v > high:
            raise argparse.ArgumentTypeError(f"expected at most {high:g}, got {text}")
        return v
    parse.__name__ = "positive number" if kind is float else "integer"
    return parse


POSITIVE = _number()
NON_NEGATIVE = _number(low=0.0, inclusive=True)
COUNT = _number(int, 1, inclusive=True)
WORKERS = _number(int, 1, inclusive=True, high=4 * (os.cpu_count() or 1))  # processes on this machine
FINITE = _number(low=-math.inf, inclusive=True)


def _version() -> str:
    import cosim

    return f"cosim {cosim.__version__}"


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog="cosim", description="Co-simulation of vehicles with inerter suspensions")
    p.add_argument("--version", action="version", version=_version())
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    b = sub.add_parser("build-fmus", help="build the built-in FMUs into the cache (only what is missing or stale)")
    b.add_argument("names", nargs="*", help="mass, strut, tyre (default: all)")
    b.add_argument("--force", action="store_true", help="rebuild even when the cache is current")
    b.set_defaults(func=_cmd_build)

    r = sub.add_parser("run", help="run an orchestration JSON (or an SSP archive) and log every signal to MCAP")
    r.add_argument("orchestration", help="orchestration JSON or .ssp file")
    options.add_arguments(r, "output", "sets", "sources", "stop_time", "step_size", "tolerance", "max_step", "log_interval",
                          "algorithm", "extrapolation", "speed", "log", default_note={"output": "out/<name>.mcap",
                                                        "stop_time": "the orchestration's",
                                                        "step_size": "the orchestration's",
                                                        "algorithm": "the orchestration's",
                                                        "extrapolation": "the orchestration's",
                                                        "speed": "the track's"})
    r.add_argument("--json", action="store_true", help="machine-readable run statistics")
    options.add_arguments(r, "live")
    r.add_argument("--port", type=_number(int, 0, inclusive=True), default=8765,
                   help="--live: the port (default 8765; 0 picks a free one)")
    r.add_argument("--host", default="127.0.0.1", help="--live: the address (default loopback only)")
    options.add_arguments(r, "epoch", default_note={"epoch": "when the run starts"})
    r.add_argument("-q", "--quiet", action="store_true")
    r.set_defaults(func=_cmd_run)

    x = sub.add_parser("export-ssp", help="write an orchestration as an SSP 1.0 archive (SSD, SSV, the FMUs)")
    x.add_argument("orchestration")
    x.add_argument("-o", "--output", required=True, help="SSP file to write")
    options.add_arguments(x, "sets", "sources", "stop_time", "step_size", "algorithm", "extrapolation")
    x.set_defaults(func=_cmd_export_ssp)

    t = sub.add_parser("track", help="write a track CSV: road step, bump, sine, ISO 8608; rail fra, german, "
                                     "curve (transition), kink (GM/TT0088)")
    t.add_argument("kind", choices=["step", "bump", "sine", "iso8608", "fra", "german", "curve", "kink"])
    t.add_argument("-o", "--output", required=True)
    t.add_argument("--height", type=FINITE, default=0.1, help="step/bump height [m]")
    t.add_argument("--at", type=FINITE, default=0.0, help="step/bump position [m]")
    t.add_argument("--width", type=POSITIVE, default=2.0, help="bump width [m]")
    t.add_argument("--amplitude", type=FINITE, default=0.02, help="sine amplitude [m]")
    t.add_argument("--wavelength", type=POSITIVE, default=10.0, help="sine wavelength [m]")
    t.add_argument("--length", type=POSITIVE, default=1000.0, help="track length [m]")
    t.add_argument("--class", dest="road_class", default="C", help="ISO 8608 class A..H")
    t.add_argument("--G", type=_number(float, 0.0, high=1.0),
                   help="Gd(n0) [m^3] at n0 = 0.1 cycle/m (overrides --class; class H is 0.016)")
    options.add_arguments(t, "speed", default_note={"speed": "20; with --duration it sets the length"}, speed=20.0)
    t.add_argument("--duration", type=POSITIVE, help="run duration [s] the track must cover at --speed")
    t.add_argument("--ds", type=POSITIVE, help="sample spacing [m] (default: 0.05; bump 0.01, sine wavelength/200, "
                                               "kink 0.1, curve 0.5; a step has none)")
    t.add_argument("--n-min", type=POSITIVE, default=0.011, help="lowest spatial frequency [cycle/m]")
    t.add_argument("--n-max", type=POSITIVE, default=2.83, help="highest spatial frequency [cycle/m]")
    t.add_argument("--waviness", type=_number(float, 0.0, high=10.0), default=2.0,
                   help="ISO 8608 exponent w (the standard's roads: 2)")
    t.add_argument("--seed", type=_number(int, 0, True, 2 ** 63 - 1), default=1, help="random seed (>= 0)")
    t.add_argument("--level", help="rail: FRA class 1-6 (default 6) or German 'low'/'high' interference")
    t.add_argument("--min-wavelength", type=POSITIVE, default=3.0, help="rail irregularities: shortest [m]")
    t.add_argument("--max-wavelength", type=POSITIVE, default=120.0, help="rail irregularities: longest [m]")
    t.add_argument("--radius", type=POSITIVE, default=200.0, help="curve/kink radius [m]")
    t.add_argument("--cant", type=FINITE, default=0.0, help="cant [m] (curve default 0.1 m in 003)")
    t.add_argument("--curvature", type=FINITE, default=0.0, help="fra/german: constant curvature [1/m]")
    t.add_argument("--transition", type=POSITIVE, default=40.0, help="curve: transition length [m]")
    t.add_argument("--lead", type=NON_NEGATIVE, default=100.0, help="curve: straight before the transition [m]")
    t.add_argument("--curve-length", type=POSITIVE, default=100.0, help="curve: steady curve after it [m]")
    t.add_argument("--span", type=POSITIVE, default=6.0, help="kink: total span [m]")
    t.add_argument("--direction", choices=["left", "right"], default="right", help="curve/kink direction")
    t.add_argument("--description")
    t.set_defaults(func=_cmd_track)

    w = sub.add_parser("vehicle", help="write a rail vehicle orchestration: train (002 car, N cars), "
                                       "four-axle (003), restrained-wheelset")
    w.add_argument("kind", choices=["train", "four-axle", "restrained-wheelset"])
    w.add_argument("-o", "--output", required=True)
    w.add_argument("--cars", type=_number(int, 1, inclusive=True, high=40), default=1,
                   help="train: number of cars (23 FMU instances each)")
    w.add_argument("--layout", help="train: S1, S2, MS1 (002 Table 4), S1-T4, S2-T5, MS1-T5, or LAYOUT@Q_LOC "
                                    "items joined by '+' with the paper's Table 3 values (S2@Q_sx, MS1@Q_sy); "
                                    "four-axle: S1, S1_a, S1_b, S2, S3, S4")
    w.add_argument("--design", help="train: a JSON design file, {\"Q_sx\": {\"layout\": \"S2\", \"c\": 1e5, "
                                    "\"b\": 5000}, ...}; locations left out keep the Table 2 S1 defaults")
    w.add_argument("--vertical-step", type=POSITIVE, help="train: the rail under the leading left wheel rises "
                                                          "this much [m] at t = 0 (input of the 002 paper's J1)")
    w.add_argument("--conicity", type=POSITIVE, default=0.5, help="four-axle: wheel conicity")
    options.add_arguments(w, "speed", default_note={"speed": "the paper's"})
    w.add_argument("--track", help="track CSV (relative to the output file); default: ideal straight track")
    options.add_arguments(w, "stop_time", default_note={"stop_time": "the track's run length"})
    w.set_defaults(func=_cmd_vehicle)

    dg = sub.add_parser("design", help="controller design: 'lq' writes LQ gains (001 eqs. 8-9) into an orchestration")
    dg.add_argument("method", choices=["lq"])
    dg.add_argument("orchestration")
    dg.add_argument("-o", "--output", required=True, help="the orchestration with the gains")
    dg.add_argument("--controller", default="controller", help="the controller instance (default controller)")
    dg.add_argument("--sprung", default="body", help="sprung-mass instance, parameter m (default body)")
    dg.add_argument("--unsprung", default="wheel", help="unsprung-mass instance, parameter m (default wheel)")
    dg.add_argument("--tyre", default="tyre", help="tyre instance, parameter k (default tyre)")
    dg.add_argument("--strut", default="strut", help="strut whose spring k the CVD law subtracts (default strut)")
    dg.add_argument("--tyre-weight", type=_number(float, 0.0, high=1e12), default=4.206e4,
                    help="cost weight on tyre deflection² [1/s^4] (default 4.206e4)")
    dg.add_argument("--working-space-weight", type=_number(float, 0.0, high=1e12), default=2.949e3,
                    help="cost weight on suspension working space² [1/s^4] (default 2.949e3; with the tyre "
                         "weight it reproduces 001 Table 2's active row)")
    dg.set_defaults(func=_cmd_design)
    ly = sub.add_parser("layout", help="a Foxglove layout for an orchestration or log: per body its motion, per "
                                       "element its force and deflection; rail: wheelsets, floors, ΣY")
    ly.add_argument("source", help="ORCH.json or LOG.mcap")
    ly.add_argument("-o", "--output", required=True, help="the layout JSON")
    ly.set_defaults(func=_cmd_layout)
    sy = sub.add_parser("synthesize", help="a passive network for a positive-real admittance (k/c/b strut) or "
                                           "impedance (R/L/C circuit)")
    sy.add_argument("function", nargs="?", help="'N / D': coefficients of s, highest power first, e.g. "
                                                 "'180.917 1.699e6 5.04e4 / 1 1054 9.891e6'")
    sy.add_argument("--from-log", metavar="RIG.mcap", help="fit Y(s) to a rig log's measured F/x first")
    sy.add_argument("--order", type=_number(int, 0, high=20), default=2, help="degree of the fitted Y(s) (default 2)")
    sy.add_argument("--displacement", default="rig.x", help="with --from-log: the displacement signal")
    sy.add_argument("--force", default="rig.load_cell", help="with --from-log: the force signal")
    sy.add_argument("--electrical", action="store_true",
                    help="the function is an impedance Z_e(s) [ohm]: an R/L/C netlist for the mechatronic unit "
                         "(default: a mechanical admittance Y(s) = F/v [N.s/m], a k/c/b strut network)")
    sy.add_argument("--method", default="auto",
                    choices=["auto", "foster1", "foster2", "cauer1", "cauer2", "bott-duffin", "minimal"])
    sy.add_argument("--into", metavar="ORCH", help="write the network into this orchestration's strut "
                                                   "(or mechatronic unit with --electrical)")
    sy.add_argument("--instance", help="the instance to write into (default strut / mechatronic)")
    sy.add_argument("-o", "--output", help="the orchestration written with --into")
    sy.add_argument("--json", action="store_true")
    sy.set_defaults(func=_cmd_synthesize)
    q = sub.add_parser("critical-speed", help="time-domain critical speed: disturb a wheelset, bisect over speed")
    q.add_argument("orchestration")
    q.add_argument("--min", type=POSITIVE, default=10.0, help="lowest speed [m/s]")
    q.add_argument("--max", type=POSITIVE, default=150.0, help="highest speed [m/s]")
    q.add_argument("--points", type=_number(int, 2, inclusive=True, high=1000), default=6,
                   help="coarse grid of speeds before narrowing")
    q.add_argument("--bracket", type=POSITIVE, default=0.005, help="relative bracket width to stop at")
    q.add_argument("--workers", type=WORKERS, help="parallel processes (default: CPUs, at most 4)")
    options.add_arguments(q, "sets")
    q.add_argument("--disturb", metavar="INSTANCE.PARAM=VALUE", help="initial disturbance (default: first "
                   "wheelset y0=0.003)")
    q.add_argument("--signal", action="append", help="signal whose oscillation is analysed (repeatable; "
                   "default: every wheelset's cog.y.x and cog.yaw.x)")
    options.add_arguments(q, "stop_time", "step_size", "tolerance", "max_step",
                          default_note={"stop_time": "the orchestration's: the length of each trial",
                                        "step_size": "the orchestration's"})
    q.add_argument("--json", action="store_true")
    q.add_argument("-q", "--quiet", action="store_true")
    q.set_defaults(func=_cmd_critical_speed)

    v = sub.add_parser("review", help="list a log's channels and each signal's min, max and RMS")
    v.add_argument("log")
    v.add_argument("--signals", nargs="*", help="glob patterns")
    v.add_argument("--j1", help="body acceleration signal for J1 (000 paper; default body.top.z.a when logged)")
    v.add_argument("--json", action="store_true")
    v.set_defaults(func=_cmd_review)

    e = sub.add_parser("export", help="export a log to CSV and/or Parquet: a time column and one per signal")
    e.add_argument("log")
    e.add_argument("--csv", help="CSV file")
    e.add_argument("--parquet", help="Parquet file (float64 columns, units in the field metadata)")
    e.add_argument("--signals", nargs="*", help="glob patterns")
    e.add_argument("--start", type=FINITE)
    e.add_argument("--end", type=FINITE)
    e.set_defaults(func=_cmd_export)

    m = sub.add_parser("modes", help="modal frequencies and damping ratios from a free or step response (ERA)")
    m.add_argument("log")
    m.add_argument("--signals", nargs="+", required=True, help="signals (or glob patterns), e.g. '*.top.z.v'")
    m.add_argument("--start", type=FINITE, default=None, help="use the response from this time on [s]")
    m.add_argument("--levels", type=_number(int, 1, inclusive=True, high=12), default=4, help="sampling-rate levels (each decimates by 8)")
    m.add_argument("--json", action="store_true")
    m.set_defaults(func=_cmd_modes)

    d = sub.add_parser("identify", help="strut frequency response F/x from a rig log, k/c/b fit, Bode plot")
    d.add_argument("log")
    d.add_argument("--displacement", default="rig.x")
    d.add_argument("--force", default="rig.load_cell")
    d.add_argument("--strut", default="strut", help="instance whose admittance is compared")
    d.add_argument("--fit", choices=["kcb", "none"], default="kcb", help="fit a parallel k, c, b (or none)")
    d.add_argument("--band", nargs=2, type=FINITE, metavar=("F0", "F1"), help="frequency band [Hz]")
    d.add_argument("--segment", type=POSITIVE, help="Welch segment [s] (default: the whole record, no window)")
    d.add_argument("--plot", help="Bode plot file (PNG or SVG; default LOG_bode.png)")
    d.add_argument("--admittance", help="compare with this k/c/b network instead of the strut's own, "
                                        "e.g. 'k || c || b; k=30940, c=2000, b=115.31'")
    d.add_argument("--json", action="store_true")
    d.set_defaults(func=_cmd_identify)

    c = sub.add_parser("compare", help="runs side by side: RMS, peak, difference and change per signal")
    c.add_argument("logs", nargs="+")
    c.add_argument("--signals", nargs="*", help="glob patterns")
    c.add_argument("--metrics", nargs="+", metavar="NAME:SIGNAL[,SIGNAL][@k=v]",
                   help="also a metric table, e.g. iso2631_wk:body.top.z.a (see cosim metrics)")
    fmt = c.add_mutually_exclusive_group()
    fmt.add_argument("--csv", action="store_true")
    fmt.add_argument("--markdown", action="store_true")
    fmt.add_argument("--json", action="store_true")
    c.set_defaults(func=_cmd_compare)

    mt = sub.add_parser("metrics", help="comfort, road-holding and track metrics of runs, side by side")
    mt.add_argument("logs", nargs="+")
    mt.add_argument("--metrics", nargs="+", metavar="NAME:SIGNAL[,SIGNAL][@k=v]",
                    help="e.g. iso2631_wk:body.top.z.a (default: the metrics that apply; see README)")
    fmt = mt.add_mutually_exclusive_group()
    fmt.add_argument("--csv", action="store_true")
    fmt.add_argument("--markdown", action="store_true")
    fmt.add_argument("--json", action="store_true")
    mt.set_defaults(func=_cmd_metrics)

    pl = sub.add_parser("plot", help="overlay runs: time series, PSDs or frequency responses to PNG/SVG")
    pl.add_argument("logs", nargs="+")
    pl.add_argument("--signals", nargs="+", required=True, help="glob patterns (frf: input first, then outputs)")
    pl.add_argument("--kind", choices=["time", "psd", "frf"], default="time")
    pl.add_argument("-o", "--output", required=True, help="plot file, .png or .svg")
    pl.add_argument("--start", type=FINITE)
    pl.add_argument("--end", type=FINITE)
    pl.add_argument("--segment", type=POSITIVE, help="Welch segment [s] for psd/frf")
    pl.set_defaults(func=_cmd_plot)

    rp = sub.add_parser("report", help="one self-contained HTML page: metadata, metrics, comparison, plots")
    rp.add_argument("logs", nargs="+")
    rp.add_argument("-o", "--output", required=True, help="HTML file")
    rp.add_argument("--signals", nargs="*", help="glob patterns of the plotted and compared signals")
    rp.add_argument("--metrics", nargs="+", metavar="NAME:SIGNAL[,SIGNAL][@k=v]",
                    help="metric specs as for cosim metrics (default: the metrics that apply)")
    rp.set_defaults(func=_cmd_report)

    rc = sub.add_parser("recover", help="rewrite a log cut short (a killed run's LOG.partial) as a whole, "
                                        "indexed MCAP with every whole chunk's messages")
    rc.add_argument("log", help="the truncated log (out/NAME.mcap.partial after a killed run)")
    rc.add_argument("-o", "--output", required=True, help="the recovered MCAP file (must not exist)")
    rc.set_defaults(func=_cmd_recover)

    f = sub.add_parser("flagship", help="run the four quarter-car orchestrations and print their comparison")
    f.add_argument("--out", default="out", help="folder for the MCAP logs")
    f.add_argument("--orchestrations", default="orchestrations")
    f.set_defaults(func=_cmd_flagship)
    for name, helptext in (("batch", "run a batch of variations of an orchestration; summary CSV and Parquet"),
                           ("optimize", "minimise a metric over bounded parameters with constraints on others")):
        s = sub.add_parser(name, help=helptext)
        s.add_argument("batch" if name == "batch" else "opt", metavar=f"{name.upper()}.json")
        s.add_argument("-o", "--out", help="output folder (default out/<file name>)")
        s.add_argument("-j", "--workers", type=WORKERS, default=2, help="local worker processes")
        s.add_argument("--scheduler", metavar="ADDRESS", help="run on this Dask scheduler (tcp://host:8786)")
        s.add_argument("--no-progress", action="store_true", help="no progress bar")
        options.add_arguments(s, "tolerance", "max_step")  # every run by tolerance: the runs' step.tolerance
        if name == "batch":
            s.add_argument("--retries", type=_number(int, 0, inclusive=True), default=1,
                           help="retries of a run whose worker died")
            s.add_argument("--dry-run", action="store_true", help="list the runs and their keys, run nothing")
            s.set_defaults(func=_cmd_batch)
        else:
            s.add_argument("--output", help="best design as an orchestration JSON (default OUT/best.json)")
            s.set_defaults(func=_cmd_optimize)
    return p


def entry() -> None:
    """Console entry point: run, then leave without interpreter teardown.

    pythonfmu's shared library keeps Python state in a static object whose destructor runs
    after the interpreter has finalised, which corrupts the heap now and then at exit (seen as
    "corrupted double-linked list", about one in four long implicit runs).  Everything cosim
    writes is closed by then, so the process flushes its streams and ends at once."""
    import os

    from cosim.fmi.extract import remove_temporaries

    code = main()
    remove_temporaries()  # os._exit skips atexit
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (BrokenPipeError, OSError):
            code = code or 2
    os._exit(code)


def _warning_line(message, category, filename, lineno, line=None) -> str:
    """A warning as one line, like the errors: ``cosim: warning: …``."""
    return f"cosim: warning: {message}\n"


def _drop_stdout() -> None:
    """After a closed pipe: send what is still buffered for stdout nowhere (no second error at exit)."""
    _drop_stream(sys.stdout)


def _drop_stream(stream) -> None:
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, stream.fileno())
    except (OSError, ValueError):
        pass


def _line(e: Exception) -> str:
    """An error's text on one line (a user's value may hold a line break)."""
    return " ".join(str(e).split("\n")).strip()


def _os_error_line(e: OSError) -> str:
    """An environment fault (permissions, a full disk, a missing folder) as one line."""
    import errno

    what = {errno.ENOSPC: "no space left on the device", errno.EDQUOT: "disk quota exceeded"}.get(
        e.errno, e.strerror or str(e))
    name = f"{e.filename}: " if e.filename else ""
    return f"cosim: error: {name}{what}"


def main(argv=None) -> int:
    """Run the command line; returns the exit code (0 ok, 1 a failed study or a bug, 2 a mistake
    in the input or the environment, 3 a run that stopped early, 130/143 interrupted)."""
    import warnings

    from cosim.errors import RunInterrupted

    warnings.formatwarning = _warning_line
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except RunInterrupted as e:
        print(f"cosim: {_line(e)}", file=sys.stderr)
        return 143 if e.signal_name == "SIGTERM" else 130
    except SimulationStopped as e:
        print(f"cosim: run stopped: {_line(e)}", file=sys.stderr)
        return 3
    except options.OptionError as e:  # the library names the option; the command line, its flag
        print(f"cosim: error: {_line(Exception(e.as_flag()))}", file=sys.stderr)
        return 2
    except CosimError as e:
        print(f"cosim: error: {_line(e)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("cosim: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        _drop_stdout()
        try:
            print("cosim: error: the output pipe was closed before cosim had written everything", file=sys.stderr)
            sys.stderr.flush()
        except OSError:  # stderr is the same closed pipe (2>&1 | head): nothing more to say
            _drop_stream(sys.stderr)
        return 2
    except OSError as e:
        print(_os_error_line(e), file=sys.stderr)
        return 2
    except MemoryError:
        print("cosim: error: out of memory: the machine could not give this command the memory it needed "
              "(fewer or shorter logs, a log interval, or a machine with more memory)", file=sys.stderr)
        return 2
    except Exception:  # noqa: BLE001 - anything else is cosim's own bug: say so under the traceback
        import traceback

        traceback.print_exc()
        print(f"cosim: this is a bug in cosim {_version().split()[-1]}, not in your input; please report it with "
              f"the command line and the traceback above", file=sys.stderr)
        return 1
