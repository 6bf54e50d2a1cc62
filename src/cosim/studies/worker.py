"""One run in a worker process: write its orchestration (and road), simulate, compute the metrics,
and write the result row durably (``result.json``, atomic rename after fsync).

``python -m cosim.studies.worker`` serves runs: one JSON payload per line on stdin, one result row
per line back on the protocol pipe (stdout at start; the real stdout is then sent to stderr so an
FMU that prints cannot corrupt it).  ``--one`` serves a single payload and exits.  The process
leaves with ``os._exit`` (see :func:`cosim.cli.entry`).
"""
from __future__ import annotations

import json
import os
import sys
import time
import traceback
from pathlib import Path

RESULT = "result.json"
MARKER = "worker.json"


def die_with_parent() -> None:
    """Linux: this process gets SIGKILL when the process (thread) that started it ends, so a worker
    never outlives its batch or its Dask worker, holding a run's log lock as an orphan.  Used as
    ``preexec_fn`` and in a forked child; elsewhere nothing."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes
    import signal

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() == 1:  # the parent died before the call: follow it now
        os._exit(1)


def write_json_durably(path: Path, data: dict) -> None:
    """Write ``data`` so that ``path`` holds either the old or the whole new content."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.unlink(missing_ok=True)  # a link planted at the temporary name is removed, never followed
    with open(tmp, "x") as f:
        json.dump(data, f, indent=1, default=str)
        f.flush()
        os.fsync(f.fileno())
    tmp.replace(path)
    try:
        fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError:
        pass


def row_of(payload: dict, status: str, error: str | None, metrics: dict, wall: float, attempt: int,
           log: str | None) -> dict:
    return {"run": payload["run"], "index": payload["index"], "case": payload["case"],
            "values": payload["values"], "seed": payload["seed"], "status": status, "error": error,
            "metrics": metrics, "metrics_key": payload["metrics_key"], "wall_time_s": wall,
            "attempts": attempt, "log": log}


def compute_metrics(log_path, specs: list[dict]) -> dict:
    from cosim.logs import read
    from cosim.studies import metrics as _metrics

    wanted = sorted({s for spec in specs for s in _metrics.signals(spec)})
    log = read(log_path, signals=wanted or None)
    return {spec["name"]: _metrics.evaluate(spec, log) for spec in specs}


def critical_speed_metrics(orch_path: Path, sets: list[str], cs: dict, run_dir: Path) -> dict:
    """A critical-speed search of one batch run; its result is also kept as ``critical_speed.json``."""
    from cosim.studies import critical_speed

    res = critical_speed.search(orch_path, cs["min"], cs["max"], points=cs.get("points", 6),
                                bracket=cs.get("bracket", 0.005), tolerance=cs.get("tolerance"),
                                workers=cs.get("workers", 1), sets=sets,
                                disturbance=cs.get("disturbance"), signals=cs.get("signals"),
                                stop_time=cs.get("stop_time"))
    write_json_durably(run_dir / "critical_speed.json", res.to_dict())
    nan = float("nan")
    bound = {"found": res.v_cr, "stable": float(cs["max"]), "unstable": float(cs["min"])}.get(res.status)
    return {"v_cr": nan if res.v_cr is None else res.v_cr, "v_cr_kmh": nan if res.v_cr is None else 3.6 * res.v_cr,
            "v_cr_bound": nan if bound is None else bound,
            "sigma_below": nan if res.sigma_below is None else res.sigma_below,
            "sigma_above": nan if res.sigma_above is None else res.sigma_above,
            "trials": len(res.trials), "numerical_trials": sum(t.numerical is not None for t in res.trials)}


def execute(payload: dict, attempt: int = 1) -> dict:
    """Run one payload in this process; return (and write) its result row."""
    from cosim import tracks as _track
    from cosim.errors import CosimError
    from cosim.logs.writer import remove_stale_partial
    from cosim.run import simulate

    run_dir = Path(payload["run_dir"])
    run_dir.mkdir(parents=True, exist_ok=True)
    write_json_durably(run_dir / MARKER, {"pid": os.getpid(), "attempt": attempt, "started": time.time()})
    t0 = time.perf_counter()
    log_path = run_dir / "run.mcap"
    remove_stale_partial(log_path)  # this run's attempt whose worker was killed: the retry replaces it
    metrics, error, status = {}, None, "ok"
    try:
        raw = dict(payload["orchestration"])
        gen = payload.get("track")
        if gen:
            args = {k: v for k, v in gen.items() if k not in ("kind", "class", "length")}
            road = _track.iso8608(gen.get("class", "C"), length=gen["length"], **args)
            path = road.write(run_dir / "track.csv", f"ISO 8608 road for batch run {payload['run']}", gen)
            raw["track"] = dict(raw["track"], file=str(Path(path).resolve()))
        orch_path = run_dir / "orchestration.json"
        from cosim.files import write_text

        write_text(orch_path, json.dumps(raw, indent=2))
        if payload.get("critical_speed"):
            metrics = critical_speed_metrics(orch_path, payload["sets"], payload["critical_speed"], run_dir)
        else:
            simulate(orch_path, output=log_path, sets=payload["sets"])
            metrics = compute_metrics(log_path, payload["metrics"])
    except CosimError as e:
        status, error = "failed", str(e)
    except MemoryError:
        status, error = "failed", "out of memory: the run needed more memory than this worker had"
    except Exception as e:  # an FMU or library failure: recorded, the batch goes on
        status, error = "failed", f"{type(e).__name__}: {e}"
        traceback.print_exc(file=sys.stderr)
    row = row_of(payload, status, error, metrics, time.perf_counter() - t0, attempt,
                 str(log_path) if log_path.exists() else None)
    write_json_durably(run_dir / RESULT, row)
    return row


def serve(one: bool = False) -> None:
    proto = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)  # anything printed by FMUs or libraries goes to stderr
    sys.stdout = sys.stderr
    for line in sys.stdin:
        if not line.strip():
            continue
        msg = json.loads(line)
        row = execute(msg["payload"], msg.get("attempt", 1))
        proto.write(json.dumps(row, default=str) + "\n")
        proto.flush()
        if one:
            break
    proto.close()


if __name__ == "__main__":
    from cosim.fmi.extract import remove_temporaries

    serve(one="--one" in sys.argv)
    remove_temporaries()
    sys.stderr.flush()
    os._exit(0)
