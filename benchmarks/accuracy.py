"""Error against step size for each master and extrapolation order (quarter cars vs monolithic).

    python benchmarks/accuracy.py [--steps 2e-3 1e-3 5e-4 2e-4]

Prints the relative error in RMS sprung-mass acceleration and in peak suspension
deflection over 5 s against the monolithic references in tests/reference.py.
"""
import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from test_quarter_car import reference_for  # noqa: E402

from cosim.logs import read  # noqa: E402
from cosim.run import simulate  # noqa: E402


def rms(x):
    return float(np.sqrt(np.mean(np.asarray(x) ** 2)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", nargs="*", type=float, default=[2e-3, 1e-3, 5e-4, 2e-4])
    ap.add_argument("--files", nargs="*", default=["quarter_car_passive.json", "quarter_car_parallel_inerter.json",
                                                   "quarter_car_skyhook.json", "quarter_car_series_inerter.json"])
    ap.add_argument("--algorithms", nargs="*", default=["auto", "jacobi", "gauss-seidel"])
    ap.add_argument("--orders", nargs="*", type=int, default=[0, 1, 2])
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp())
    print(f"{'orchestration':34s} {'algorithm':13s} {'order':>5s} " + " ".join(f"{'h=' + format(h, 'g'):>17s}" for h in a.steps))
    print(f"{'':34s} {'':13s} {'':>5s} " + " ".join(f"{'rms% / peak%':>17s}" for _ in a.steps))
    for f in a.files:
        for alg in a.algorithms:
            for order in a.orders:
                cells = []
                for h in a.steps:
                    try:
                        res = simulate(ROOT / "orchestrations" / f, output=tmp / "a.mcap", step_size=h,
                                       algorithm=alg, extrapolation=order)
                        log = read(res.log_path)
                        acc_ref, d_ref = reference_for(f, log.time)
                        e1 = 100 * abs(rms(log["body.top.z.a"]) - rms(acc_ref)) / rms(acc_ref)
                        e2 = 100 * abs(np.abs(log["strut.deflection"]).max() - np.abs(d_ref).max()) / np.abs(d_ref).max()
                        cells.append(f"{e1:8.4f}/{e2:8.4f}")
                    except Exception:  # noqa: BLE001 - a diverged run is a result
                        cells.append(f"{'diverged':>17s}")
                print(f"{f:34s} {alg:13s} {order:5d} " + " ".join(cells), flush=True)


if __name__ == "__main__":
    import os
    import sys

    main()
    sys.stdout.flush()
    os._exit(0)  # skip interpreter teardown: see cosim.cli.entry
