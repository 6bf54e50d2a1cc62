"""Time the 002 paper's whole single-car set: every printed design's critical speed as one batch.

    python benchmarks/bench_002_designs.py [--workers 2]

Runs ``orchestrations/batch_002_designs.json`` (11 designs, a critical-speed search each, 3 s
trials at 2 ms) in a temporary folder with ``--workers`` local processes and prints the wall time,
each search's time and V_cr.  The target (issue 17): under 30 minutes on 2 workers.
"""
import argparse
import platform
import tempfile
import time
from pathlib import Path

from cosim.studies import batch

ROOT = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    b = batch.load(ROOT / "orchestrations" / "batch_002_designs.json")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = batch.run(b, Path(tmp) / "out", workers=args.workers, progress=False)
        wall = time.perf_counter() - t0
    print(f"machine: {platform.machine()}, Python {platform.python_version()}, {args.workers} workers")
    print(f"{'design':10s} {'V_cr m/s':>9s} {'km/h':>7s} {'trials':>6s} {'search s':>8s}")
    for r in res.rows:
        m = r["metrics"]
        print(f"{r['case']:10s} {m.get('v_cr', float('nan')):9.2f} {m.get('v_cr_kmh', float('nan')):7.1f} "
              f"{m.get('trials', 0):6d} {r['wall_time_s']:8.1f}")
    print(f"{len(res.rows)} designs, {res.failed} failed, in {wall / 60:.1f} min (target: under 30 min)")


if __name__ == "__main__":
    main()
