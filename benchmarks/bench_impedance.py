"""What impedance coupling buys on the 002 car: the S1 car per simulated second, and the S2 trial.

    python benchmarks/bench_impedance.py [--repeat 3]

1. The 002 S1 car (orchestrations/car_002_S1.json, logged as shipped): plain Jacobi at h = 0.25 ms,
   the step it needed before impedance coupling, against `auto` at the shipped 2 ms (and at 1 ms):
   wall time per simulated second and µs per step.
2. A 3 s critical-speed trial (cosim.studies.critical_speed's own trial: 100 m/s, the first
   wheelset disturbed, the wheelsets' lateral motion logged) of the S2 car against the S1 car,
   both at their shipped 2 ms under `auto` (S2 needed the implicit master before).

Each measurement runs in a child process; the variants are interleaved in every repetition
(this 2-core VM is noisy), and the script prints each repetition's ratio and the medians.
"""
import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ORCH = ROOT / "orchestrations"

RUN = r"""
import json, os, sys, time
from cosim.run import simulate
path, alg, h, stop = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
t0 = time.perf_counter()
res = simulate(path, output=sys.argv[5], algorithm=alg, step_size=h, stop_time=stop, sets=["ws1.y0=0.003"])
wall = time.perf_counter() - t0
print(json.dumps({"wall": wall, "loop": res.stats.wall_time, "steps": res.stats.steps}))
sys.stdout.flush(); os._exit(0)
"""

TRIAL = r"""
import json, os, sys, time
from cosim.studies import critical_speed as cs
path = sys.argv[1]
signals = [f"ws{k}.cog.{c}.x" for k in range(1, 5) for c in ("y", "yaw")]
t0 = time.perf_counter()
r = cs._trial((path, 100.0, ["ws1.y0=0.003"], signals, 3.0, None))
print(json.dumps({"wall": time.perf_counter() - t0, "sigma": r.get("sigma")}))
sys.stdout.flush(); os._exit(0)
"""


def child(code: str, *args) -> dict:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True, env=env)
    if out.returncode != 0:
        raise SystemExit(out.stderr[-2000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


def car(repeat: int, tmp: Path) -> None:
    stop = 4.0
    variants = [("jacobi", 2.5e-4), ("auto", 2e-3), ("auto", 1e-3)]
    runs = {v: [] for v in variants}
    for _ in range(repeat):
        for alg, h in variants:
            runs[(alg, h)].append(child(RUN, ORCH / "car_002_S1.json", alg, h, stop, tmp / "car.mcap"))
    print(f"1. 002 S1 car, {stop:g} s simulated, logged as shipped (decimation 4), median of {repeat}")
    print(f"   {'variant':22s} {'stepping s / s sim':>19s} {'whole call s / s sim':>21s} {'µs/step':>9s}")
    for (alg, h), rs in runs.items():
        loop = [r["loop"] / stop for r in rs]
        whole = [r["wall"] / stop for r in rs]
        us = [1e6 * r["loop"] / r["steps"] for r in rs]
        print(f"   {alg + f' at {h * 1e3:g} ms':22s} {statistics.median(loop):19.3f} {statistics.median(whole):21.3f} "
              f"{statistics.median(us):9.0f}")
    for alg, h in variants[1:]:
        for what in ("loop", "wall"):
            ratios = [a[what] / b[what] for a, b in zip(runs[variants[0]], runs[(alg, h)])]
            label = "stepping" if what == "loop" else "whole call"
            print(f"   jacobi at 0.25 ms / {alg} at {h * 1e3:g} ms per simulated second ({label}): median "
                  f"{statistics.median(ratios):.2f}x ({', '.join(f'{x:.2f}' for x in ratios)})")


def trials(repeat: int) -> None:
    walls = {"S1": [], "S2": []}
    for _ in range(repeat):
        for layout in walls:
            walls[layout].append(child(TRIAL, ORCH / f"car_002_{layout}.json")["wall"])
    ratios = [b / a for a, b in zip(walls["S1"], walls["S2"])]
    print(f"2. 3 s critical-speed trial at 100 m/s under auto (2 ms), whole call incl. set-up, median of {repeat}")
    print(f"   S1 {statistics.median(walls['S1']):.2f} s, S2 {statistics.median(walls['S2']):.2f} s; "
          f"S2 / S1 median {statistics.median(ratios):.2f} ({', '.join(f'{x:.2f}' for x in ratios)})")


def main() -> None:
    import tempfile

    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    with tempfile.TemporaryDirectory() as d:
        car(a.repeat, Path(d))
    trials(a.repeat)


if __name__ == "__main__":
    main()
