"""Speed of the shipped vehicles: µs per step, µs per FMU-step and real-time factor, logged as shipped.

    python benchmarks/bench_speed.py [--repeat 3] [--baseline TREE] [--only quarter,car_S1]

Runs (each in a child process, at its shipped step size, logging as shipped, BLAS on one thread):

- ``quarter``: orchestrations/quarter_car_parallel_inerter.json (4 FMUs, 5 s);
- ``car_S1``, ``car_S2``: the 002 cars (23 and 27 FMUs; 2 s, the first wheelset displaced 3 mm);
- ``four_axle``: the 003 vehicle S1 over the first 10 s of its 5 km track;
- ``car_S2_implicit``: the S2 car as it ran before impedance coupling (implicit master, IQN-ILS
  reusing 16 steps, h = 0.25 ms, 0.25 s, logging off).

Reported per variant: the stepping loop (the master's timer) and the whole call (loading,
extraction, instantiation, the loop, closing the log).  ``--baseline TREE`` runs the same cases
with another checkout's ``src`` and ``fmus`` (e.g. ``git worktree add /tmp/base main``): the variants are
interleaved in every repetition (this 2-core VM is noisy) and the ratios printed per
repetition and as a median.  Numbers depend on the machine: report them with its description.
"""
import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ORCH = ROOT / "orchestrations"

IMPLICIT = {"name": "implicit", "extrapolation": 2, "tolerance": 1e-5, "max_iterations": 300,
            "acceleration": {"name": "iqn-ils", "relaxation": 0.1, "reuse": 16}, "step_size": 2.5e-4}
CASES = {  # name: (orchestration, stop time [s], --set, algorithm block replacing the shipped one)
    "quarter": ("quarter_car_parallel_inerter.json", 5.0, [], None),
    "car_S1": ("car_002_S1.json", 2.0, ["ws1.y0=0.003"], None),
    "car_S2": ("car_002_S2.json", 2.0, ["ws1.y0=0.003"], None),
    "four_axle": ("four_axle_S1.json", 10.0, [], None),
    # the S2 car as it ran before impedance coupling: implicit, IQN-ILS, h = 0.25 ms (logging off)
    "car_S2_implicit": ("car_002_S2.json", 0.25, ["ws1.y0=0.003"], IMPLICIT),
}

RUN = r"""
import json, os, sys, time
from pathlib import Path
t0 = time.perf_counter()
from cosim.run import simulate
path, stop, out, sets, alg = sys.argv[1], float(sys.argv[2]), sys.argv[3], json.loads(sys.argv[4]), json.loads(sys.argv[5])
kw = {"output": out}
if alg:  # a copy beside the original (its relative paths hold) with the algorithm block replaced
    raw = json.loads(Path(path).read_text())
    raw["step_size"] = alg.pop("step_size", raw["step_size"])
    raw["algorithm"] = alg
    path = Path(path).with_name(f"_bench_{os.getpid()}.json")
    path.write_text(json.dumps(raw))
    kw = {"log": False}
try:
    res = simulate(path, stop_time=stop, sets=sets, **kw)
finally:
    if alg:
        path.unlink()
wall = time.perf_counter() - t0
print(json.dumps({"wall": wall, "loop": res.stats.wall_time, "steps": res.stats.steps,
                  "h": res.stats.sim_time / res.stats.steps}))
sys.stdout.flush(); os._exit(0)
"""


def fmu_count(orch: str) -> int:
    return len(json.loads((ORCH / orch).read_text())["instances"])


def child(tree: Path, case: str, out: Path) -> dict:
    """One run with ``tree``'s src/ and fmus/ (its FMUs are built on first use, cached by content)."""
    orch, stop, sets, alg = CASES[case]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", PYTHONPATH=str(tree / "src"),
               COSIM_FMU_SOURCES=str(tree / "fmus"))
    r = subprocess.run([sys.executable, "-c", RUN, str(ORCH / orch), str(stop), str(out), json.dumps(sets),
                        json.dumps(alg)],
                       capture_output=True, text=True, env=env)
    if r.returncode != 0:
        raise SystemExit(f"{case} ({tree}): {r.stderr[-2000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--baseline", type=Path, help="another checkout whose src/ to compare against")
    ap.add_argument("--only", default="quarter,car_S1,car_S2,four_axle", help="comma-separated cases of " + ", ".join(CASES))
    a = ap.parse_args()
    cases = a.only.split(",")
    variants = {"this": ROOT}
    if a.baseline:
        variants = {"baseline": a.baseline.resolve(), **variants}
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
          f"median of {a.repeat}, variants interleaved")
    runs = {(c, v): [] for c in cases for v in variants}
    with tempfile.TemporaryDirectory() as d:
        for k in range(a.repeat):
            for c in cases:
                for v, tree in variants.items():
                    runs[(c, v)].append(child(tree, c, Path(d) / f"{c}_{v}_{k}.mcap"))
    print(f"{'case':10s} {'variant':9s} {'FMUs':>4s} {'h ms':>5s} {'µs/step':>8s} {'µs/FMU-step':>11s} "
          f"{'RTF loop':>8s} {'RTF call':>8s}")
    for c in cases:
        n = fmu_count(CASES[c][0])
        for v in variants:
            rs = runs[(c, v)]
            us = statistics.median(1e6 * r["loop"] / r["steps"] for r in rs)
            h = rs[0]["h"]
            rtf_loop = statistics.median(r["steps"] * r["h"] / r["loop"] for r in rs)
            rtf_call = statistics.median(r["steps"] * r["h"] / r["wall"] for r in rs)
            print(f"{c:10s} {v:9s} {n:4d} {1e3 * h:5.2f} {us:8.0f} {us / n:11.1f} {rtf_loop:8.1f} {rtf_call:8.1f}")
        if a.baseline:
            ratios = [b["loop"] / t["loop"] for b, t in zip(runs[(c, "baseline")], runs[(c, "this")])]
            print(f"{'':10s} baseline / this, stepping: median {statistics.median(ratios):.2f}x "
                  f"({', '.join(f'{x:.2f}' for x in ratios)})")


if __name__ == "__main__":
    main()
