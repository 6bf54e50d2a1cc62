"""Batch speed-up: 20 quarter-car runs serially in one process against 2 (and 1) local workers.

    python benchmarks/bench_batch.py [--runs 20] [--stop-time 5] [--workers 2] [--repeat 3]

Serial: the same work as a batch run (write the run's orchestration, simulate with logging,
read the log back, compute the metrics, write result.json) done one after another in this
process, each run timed.  Batch: ``cosim.studies.batch`` with the local runner (persistent worker
processes), timed end to end including worker start-up and the summary (CSV and Parquet); it
runs before the serial runs, so the workers it forks inherit no loaded FMU.  The grid is strut.c over the
parallel-inerter quarter car on the 0.1 m step (gauss-seidel, h = 1 ms).  Prints the wall times,
µs per step and the ratio batch / serial (the issue asks for ≤ 0.6 with 2 workers on 2 cores).
"""
import argparse
import json
import os
import platform
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def cpu(who) -> float:
    r = resource.getrusage(who)
    return r.ru_utime + r.ru_stime


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--stop-time", type=float, default=5.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()

    from cosim.fmi import build as fmubuild
    from cosim.studies import batch
    from cosim.studies.worker import execute

    fmubuild.build()
    tmp = Path(tempfile.mkdtemp(prefix="cosim_bench_batch_"))
    spec = {"orchestration": str(ROOT / "orchestrations" / "quarter_car_parallel_inerter.json"),
            "set": {"stop_time": a.stop_time},
            "grid": {"strut.c": [1000.0 + 100.0 * i for i in range(a.runs)]},
            "metrics": [{"name": "rms_body_acc", "fn": "rms", "signal": "body.top.z.a"},
                        {"name": "peak_deflection", "fn": "peak", "signal": "strut.deflection"}]}
    (tmp / "batch.json").write_text(json.dumps(spec))
    b = batch.load(tmp / "batch.json")
    steps = a.runs * round(a.stop_time / 1e-3)

    load0 = os.getloadavg()[0]
    serial, times, cpus, phases = [], {w: [] for w in sorted({1, a.workers})}, {}, {}
    for rep in range(a.repeat):
        # the batches first, so that this process has loaded no FMU when the runner forks its workers
        metrics = {}
        for w in times:
            c0, e0, t0 = cpu(resource.RUSAGE_CHILDREN), time.time(), time.perf_counter()
            res = batch.run(b, tmp / f"batch{w}_{rep}", workers=w, progress=False)
            times[w].append(time.perf_counter() - t0)
            cpus.setdefault(w, []).append(cpu(resource.RUSAGE_CHILDREN) - c0)
            assert res.failed == 0 and res.skipped == 0
            metrics[w] = [r["metrics"] for r in res.rows]
            starts = [json.loads((tmp / f"batch{w}_{rep}" / "runs" / r.key / "worker.json").read_text())["started"]
                      for r in b.runs]
            ends = [st + r["wall_time_s"] for st, r in zip(starts, res.rows)]
            phases.setdefault(w, []).append((min(starts) - e0, e0 + times[w][-1] - max(ends)))
        payloads = [r.payload(tmp / f"serial_{rep}" / r.key, b.metrics, b.metrics_key, None) for r in b.runs]
        c0, t0 = cpu(resource.RUSAGE_SELF), time.perf_counter()
        rows = [execute(p) for p in payloads]
        serial.append(time.perf_counter() - t0)
        cpus.setdefault(0, []).append(cpu(resource.RUSAGE_SELF) - c0)
        assert all(r["status"] == "ok" for r in rows)
        assert all(m == [r["metrics"] for r in rows] for m in metrics.values())

    med = statistics.median
    s_med = med(serial)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"load average before {load0:.2f}, after {os.getloadavg()[0]:.2f} (other processes share the cores)")
    print(f"{a.runs} runs x {a.stop_time:g} s at h = 1 ms ({steps} steps in all), logging every signal; "
          f"{a.repeat} repetitions, each batch then serial; medians, ratio = median of the repetitions' ratios")
    print("(CPU: seconds of CPU the runs got; CPU/wall: cores they had on average)")
    print(f"serial, one process       {s_med:8.2f} s   {1e6 * s_med / steps:7.1f} µs/step   ratio 1.00   "
          f"CPU {med(cpus[0]):6.2f} s, CPU/wall {med(cpus[0]) / s_med:.2f}   "
          f"(all: {', '.join(f'{x:.2f}' for x in serial)} s)")
    for w, ts in times.items():
        t = med(ts)
        ratios = [x / y for x, y in zip(ts, serial)]
        print(f"batch, {w} worker process{'es' if w > 1 else '  '} {t:8.2f} s   {1e6 * t / steps:7.1f} µs/step   "
              f"ratio {med(ratios):.2f}   CPU {med(cpus[w]):6.2f} s, CPU/wall {med(cpus[w]) / t:.2f}   "
              f"(ratios {', '.join(f'{r:.2f}' for r in ratios)}; first run started after "
              f"{med(p[0] for p in phases[w]):.2f} s, summary written {med(p[1] for p in phases[w]):.2f} s "
              f"after the last run)")
    sys.stdout.flush()
    os._exit(0)  # skip interpreter teardown: see cosim.cli.entry


if __name__ == "__main__":
    main()
