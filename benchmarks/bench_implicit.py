"""Cost of implicit coupling on the one-wheel train (000 paper), h = 1e-4 s, 3 s, logging off.

    python benchmarks/bench_implicit.py

A1 (no inerter) runs under Jacobi and under the implicit master, so the price of
iterating with rollback shows; A2 (b = 6501 kg on a 250 kg bogie) and B3
(b = 61873 kg beside a 350 kg wheel) need the implicit master.  Prints mean
coupling iterations per step, µs per step and wall time.
"""
import json
import tempfile
from pathlib import Path

from cosim.run import simulate

ROOT = Path(__file__).resolve().parents[1] / "orchestrations"


def with_acceleration(name: str, accel: dict) -> Path:
    raw = json.loads((ROOT / f"one_wheel_train_{name}.json").read_text())
    raw["algorithm"]["acceleration"] = accel
    p = Path(tempfile.mkdtemp()) / f"{name}_{accel['name']}.json"
    p.write_text(json.dumps(raw))
    return p


def row(label, path, **kw):
    try:
        s = simulate(path, log=False, **kw).stats
        its = f"{s.iterations_per_step:10.2f}" if s.iterations else f"{'–':>10s}"
        print(f"{label:44s} {its} {s.us_per_step:10.1f} {s.wall_time:9.2f}", flush=True)
    except Exception as e:  # noqa: BLE001 - a scheme that fails is a result too
        print(f"{label:44s} {'failed: ' + str(e)[:60]}", flush=True)


def main():
    print("one-wheel train, h = 1e-4 s, 3 s (30000 steps), 6 pythonfmu FMUs, logging off")
    print(f"{'case':44s} {'it/step':>10s} {'µs/step':>10s} {'wall [s]':>9s}")
    row("A1 Jacobi (explicit, extrapolation 2)", ROOT / "one_wheel_train_A1.json", algorithm="jacobi")
    row("A1 implicit IQN-ILS", ROOT / "one_wheel_train_A1.json")
    row("A1 implicit constant relaxation 0.3", with_acceleration("A1", {"name": "constant", "relaxation": 0.3}))
    row("A2 Jacobi", ROOT / "one_wheel_train_A2.json", algorithm="jacobi")
    row("A2 implicit IQN-ILS", ROOT / "one_wheel_train_A2.json")
    row("A2 implicit IQN-ILS without reuse", with_acceleration("A2", {"name": "iqn-ils", "reuse": 0}))
    row("B3 implicit IQN-ILS", ROOT / "one_wheel_train_B3.json")
    row("B3 implicit Aitken", with_acceleration("B3", {"name": "aitken", "relaxation": 0.3}))


if __name__ == "__main__":
    import os
    import sys

    main()
    sys.stdout.flush()
    os._exit(0)  # skip interpreter teardown: see cosim.cli.entry
