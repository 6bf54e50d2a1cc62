"""Streaming log review at scale: write two MCAP logs of N messages (default 10^7) and compare
two of their signals with ``cosim compare``; print the time and the peak memory of each phase.

    python benchmarks/bench_log_review.py [N] [--keep] [--reuse] [--baseline]
    # logs go to /tmp/cosim_bench_{a,b}.mcap; --keep leaves them, --reuse takes them if there

The compare runs in a child process (the real command line), so its peak resident memory
(ru_maxrss of the child) is its own, not the writer's.  ``--baseline`` also times reading the two
signals whole with ``cosim.log.read`` in a child, for the ratio.
"""
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from cosim.logs import McapLog

GROUPS = {"body": ["top.z.x", "top.z.v", "top.z.a"], "strut": ["force", "deflection"], "tyre": ["load"]}


def write(path: Path, n: int, dt: float, phase: float) -> float:
    """A log of n messages of synthetic signals (sines at 1.3 and 11 Hz); returns seconds."""
    log = McapLog(path, GROUPS, {"description": "benchmark"}, {})
    t0 = time.perf_counter()
    block = 100_000
    for k0 in range(0, n, block):
        t = (np.arange(k0, min(n, k0 + block)) * dt)
        w = 2 * np.pi * t
        rows = np.column_stack([np.sin(1.3 * w + phase), np.cos(1.3 * w), np.sin(11 * w) + phase,
                                1e3 * np.sin(1.3 * w + phase), 0.01 * np.sin(11 * w), 500 * np.cos(11 * w)])
        for ti, row in zip(t, rows):
            log.write(float(ti), row)
    log.close()
    return time.perf_counter() - t0


def child(args) -> tuple[float, float, str]:
    """Run a command in a child; returns (seconds, its peak RSS [MB], stdout)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.perf_counter()
    r = subprocess.run(args, capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return wall, max(peak, before) / 1024.0, r.stdout


def main() -> None:
    n = int(float(next((a for a in sys.argv[1:] if not a.startswith("--")), "1e7")))
    dt = 1e-3
    a, b = Path("/tmp/cosim_bench_a.mcap"), Path("/tmp/cosim_bench_b.mcap")
    if "--reuse" in sys.argv and a.exists() and b.exists():
        from cosim.logs import time_span

        n = time_span(a)[2]
        print(f"reusing 2 logs of {n} messages ({a.stat().st_size / 1e6:.0f} + {b.stat().st_size / 1e6:.0f} MB)")
    else:
        wa = write(a, n, dt, 0.0)
        wb = write(b, n, dt, 0.1)
        print(f"wrote 2 logs of {n} messages ({a.stat().st_size / 1e6:.0f} + {b.stat().st_size / 1e6:.0f} MB) "
              f"in {wa:.1f} + {wb:.1f} s: {1e6 * (wa + wb) / (2 * n):.2f} µs per message")
    sig = ["body.top.z.a", "strut.force"]
    wall, peak, out = child([sys.executable, "-m", "cosim", "compare", str(a), str(b), "--signals", *sig, "--json"])
    rows = json.loads(out)
    print(f"cosim compare of {len(sig)} signals: {wall:.1f} s ({1e6 * wall / (2 * n):.2f} µs per message read), "
          f"peak memory {peak:.0f} MB (ru_maxrss of the child)")
    for r in rows:
        print(f"  {r['signal']:14s} {Path(r['run']).name:20s} rms {r['rms']:.6g}  change {r['change_pct']:+.3f} %")
    if "--baseline" in sys.argv:
        code = ("from cosim.logs import read; d = read(%r, signals=%r); e = read(%r, signals=%r); "
                "print(d.time.size + e.time.size)") % (str(a), sig, str(b), sig)
        wall_r, peak_r, _ = child([sys.executable, "-c", code])
        print(f"read() of the same two signals of both logs into memory: {wall_r:.1f} s, peak {peak_r:.0f} MB")
    if "--keep" not in sys.argv:
        a.unlink()
        b.unlink()
    sys.stdout.flush()
    os._exit(0)


if __name__ == "__main__":
    main()
