"""The quarter car with its tyre as cosim's FMI 2.0 (pythonfmu) FMU or as the FMI 3.0 C tyre of the tests
(tests/c_fmus3.py, the same equations): µs per step of the master loop and the ratio, per algorithm, the
variants interleaved in one process (5 s of the 0.1 m step road at h = 1 ms, no log).

    python benchmarks/bench_fmi3.py [--rounds 3]
"""
import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

import c_fmus3  # noqa: E402

from cosim.run import simulate  # noqa: E402

ALGORITHMS = ("auto", "jacobi", "gauss-seidel", "implicit")


def orchestration(folder: Path, tyre: str, algorithm: str) -> Path:
    spec = json.loads((ROOT / "orchestrations" / "quarter_car_passive.json").read_text())
    spec["instances"]["tyre"]["fmu"] = tyre
    spec["algorithm"] = {"name": algorithm, "extrapolation": 2}
    spec["track"]["file"] = str(ROOT / "orchestrations" / spec["track"]["file"])
    p = folder / f"{algorithm}_{Path(tyre).stem}.json"
    p.write_text(json.dumps(spec))
    return p


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        tyre3 = str(c_fmus3.build("tyre", folder))
        times = {(a, v): [] for a in ALGORITHMS for v in ("fmi2", "fmi3")}
        for _ in range(args.rounds):
            for a in ALGORITHMS:
                for v, tyre in (("fmi2", "tyre"), ("fmi3", tyre3)):
                    s = simulate(orchestration(folder, tyre, a), log=False).stats
                    times[(a, v)].append(1e6 * s.wall_time / s.steps)
    print(f"{'algorithm':14s} {'FMI 2.0 tyre':>14s} {'FMI 3.0 tyre':>14s} {'ratio':>7s}   (µs/step, median of "
          f"{args.rounds})")
    for a in ALGORITHMS:
        t2, t3 = (statistics.median(times[(a, v)]) for v in ("fmi2", "fmi3"))
        print(f"{a:14s} {t2:14.1f} {t3:14.1f} {t2 / t3:7.2f}")


if __name__ == "__main__":
    main()
