"""Work-precision of step control: error against the monolithic model vs wall time, fixed steps and
tolerances, on the same FMUs.

    python benchmarks/bench_step_control.py [--repeat 3] [--only quarter_step,quarter_iso,train_A2,car_S1]
        [--plot out/step_control.png]

Cases (each run in this process, logging every signal, the stepping loop timed by the master):

- ``quarter_step``: the 001 quarter car with its b = 6 kg inerter on the 0.1 m road step, 5 s; error:
  the RMS of a(t) − a_ref(t) of the body acceleration over the RMS of a_ref; ``quarter_step_2ms``: the
  same with the tolerance runs' largest step 2 ms;
- ``quarter_iso``: the same car on an ISO 8608 class C road at 20 m/s (seed 7), 20 s; the reference
  is the monolithic state space driven by the same piecewise-linear profile (scipy.signal.lsim);
- ``train_A2``: the 000 one-wheel train A2 after its 1 mm rail step, 3 s; error on the body's z;
- ``car_S1``: the 002 S1 car at 100 m/s, the leading wheelset displaced 3 mm, 3 s; error on every
  wheelset's lateral displacement (the largest of the four relative RMS errors).

The reference is sampled on a fine uniform grid and interpolated to each log's own times (an uneven
grid for a run by tolerance).  Variants are interleaved in every repetition (this 2-core VM is
noisy) and the median wall time of the stepping loop is reported with µs per step.  For each
tolerance the verdict compares its wall time with the fastest fixed step whose error is no larger.
"""
import argparse
import json
import os
import statistics
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
ORCH = ROOT / "orchestrations"

import reference as ref  # noqa: E402

from cosim.logs import read  # noqa: E402
from cosim.run import simulate  # noqa: E402

TMP = Path(tempfile.mkdtemp(prefix="cosim_bench_sc_"))


def _params(raw):
    return {i: s.get("parameters", {}) for i, s in raw["instances"].items()}


def quarter(road: str):
    raw = json.loads((ORCH / "quarter_car_parallel_inerter.json").read_text())
    p = _params(raw)
    ms, mu, k, c, b, kt = (p["body"]["m"], p["wheel"]["m"], p["strut"]["k"], p["strut"]["c"], p["strut"]["b"],
                           p["tyre"]["k"])
    raw["track"]["file"] = str(ORCH / raw["track"]["file"])
    stop = 5.0
    if road == "iso":
        from cosim.tracks import road as roads

        stop = 20.0
        tr = roads.iso8608("C", length=20.0 * stop + 50.0, ds=0.05, seed=7)
        raw["track"]["file"] = str(tr.write(TMP / "iso_C.csv"))
    raw["stop_time"] = stop
    path = TMP / f"quarter_{road}.json"
    path.write_text(json.dumps(raw))
    t_ref = np.linspace(0.0, stop, int(stop / 2.5e-5) + 1)
    if road == "step":
        a_ref, _ = ref.parallel(ms, mu, k, c, b, kt, 0.1, t_ref)
    else:
        a_ref = _lsim_quarter(ms, mu, k, c, b, kt, tr, raw["track"]["speed"], t_ref)
    return path, [], lambda log: _rel_rms_error(log.time, log["body.top.z.a"], t_ref, a_ref)


def _lsim_quarter(ms, mu, k, c, b, kt, tr, speed, t):
    """Body acceleration of the S2 quarter car driven by the road z(s = V·t) (piecewise linear)."""
    from scipy.signal import lsim

    M = np.array([[ms + b, -b], [-b, mu + b]])
    Mi = np.linalg.inv(M)
    K = np.array([[k, -k], [-k, k + kt]])
    C = np.array([[c, -c], [-c, c]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Mi @ K, -Mi @ C]])
    B = np.concatenate([np.zeros(2), Mi @ np.array([0.0, kt])])[:, None]
    Cout, D = A[2:3], B[2:3]
    z = np.interp(speed * t, tr.distance, tr.columns["z"])
    x0 = np.zeros(4)  # as the FMUs start: at rest at x = 0, whatever the road height there
    _, y, _ = lsim((A, B, Cout, D), z, t, X0=x0, interp=True)
    return y


def train_a2():
    path = ORCH / "one_wheel_train_A2.json"
    raw = json.loads(path.read_text())

    def strut(inst):
        q = raw["instances"][inst]["parameters"]
        return {"network": q["network"], "k": q["k"], "c": q["c"], "b": q.get("b", 0.0)}

    t_ref = np.linspace(0.0, float(raw["stop_time"]), 240001)
    z_ref, _ = ref.one_wheel_train(strut("q1"), strut("q2"), t_ref)
    return path, [], lambda log: _rel_rms_error(log.time, log["body.top.z.x"], t_ref, z_ref)


def car_s1():
    from cosim.vehicles import rail as vehicles

    orch = vehicles.train_002(cars=1, layout="S1", speed=100.0, stop_time=3.0)
    orch["log"] = {"signals": ["*.cog.*"]}
    path = TMP / "car_S1.json"
    path.write_text(json.dumps(orch))
    veh = ref.rail_vehicle_from_orchestration(orch)
    t_ref = np.arange(0.0, 3.0 + 1e-9, 1e-4)
    q = veh.response(100.0, {("ws1", "y"): 0.003}, t_ref)

    def err(log):
        return max(_rel_rms_error(log.time, log[f"{w}.cog.y.x"], t_ref, q[:, veh.index[(w, "y")]])
                   for w in ("ws1", "ws2", "ws3", "ws4"))
    return path, ["ws1.y0=0.003"], err


def _rel_rms_error(t, x, t_ref, x_ref) -> float:
    d = x - np.interp(t, t_ref, x_ref)
    w = np.diff(t)  # over time: the log's steps are uneven under a tolerance
    num = np.sum(0.5 * (d[1:] ** 2 + d[:-1] ** 2) * w)
    den = np.sum(0.5 * (x_ref[1:] ** 2 + x_ref[:-1] ** 2) * np.diff(t_ref)) * (t[-1] - t[0]) / (t_ref[-1] - t_ref[0])
    return float(np.sqrt(num / den))


CASES = {  # name: (setup, fixed steps [s], tolerances, maximum step for the tolerance runs [s])
    "quarter_step": (lambda: quarter("step"), [4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4], [1e-2, 3e-3, 1e-3, 3e-4, 1e-4], None),
    "quarter_step_2ms": (lambda: quarter("step"), [2e-3, 1e-3, 5e-4], [1e-2, 1e-3, 1e-4], 0.002),
    "quarter_iso": (lambda: quarter("iso"), [4e-3, 2e-3, 1e-3, 5e-4], [3e-2, 1e-2, 3e-3], None),
    "train_A2": (train_a2, [5e-4, 2.5e-4, 1.25e-4], [1e-2, 3e-3, 1e-3, 3e-4], None),
    "car_S1": (car_s1, [4e-3, 2e-3, 1e-3, 5e-4], [1e-2, 3e-3, 1e-3, 3e-4], 0.008),
}


def run(path, sets, err, kw):
    out = TMP / "run.mcap"
    if out.exists():
        out.unlink()
    try:
        res = simulate(path, output=out, sets=sets, **kw)
    except Exception as e:  # a fixed step that runs away: no point on the picture
        return None, None, None, type(e).__name__
    e = err(read(out))
    if not e < 1.0:  # ran away without reaching 1e100 by the end
        return None, None, None, f"ran away (relative error {e:.2g})"
    return res.stats.wall_time, res.stats.steps, e, ""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--only", default=",".join(CASES))
    ap.add_argument("--plot", help="write the work-precision picture (PNG) here")
    a = ap.parse_args()
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    print(f"work-precision, {os.cpu_count()}-core machine, median of {a.repeat} interleaved repetitions")
    pictures = {}
    for name in a.only.split(","):
        setup, steps, tols, h_max = CASES[name]
        path, sets, err = setup()
        variants = [(f"h={h:g}", dict(step_size=h)) for h in steps] + \
                   [(f"tol={tol:g}", dict(tolerance=tol, **({"max_step": h_max, "step_size": min(h_max, 8e-3)}
                                                            if h_max else {}))) for tol in tols]
        walls = {v: [] for v, _ in variants}
        facts = {}
        for _ in range(a.repeat):
            for label, kw in variants:
                wall, n, e, failed = run(path, sets, err, kw)
                if failed:
                    facts[label] = (None, None, failed)
                    continue
                walls[label].append(wall)
                facts[label] = (n, e, "")
        print(f"\n{name}")
        print(f"  {'variant':12s} {'steps':>7s} {'error':>10s} {'wall [s]':>9s} {'µs/step':>8s}")
        rows = []
        for label, _ in variants:
            n, e, failed = facts[label]
            if failed:
                print(f"  {label:12s} {'':>7s} {'':>10s} {'':>9s} {'':>8s}  {failed}")
                continue
            w = statistics.median(walls[label])
            rows.append((label, n, e, w))
            print(f"  {label:12s} {n:7d} {e:10.3e} {w:9.3f} {1e6 * w / n:8.0f}")
        fixed = [r for r in rows if r[0].startswith("h=")]
        for label, n, e, w in (r for r in rows if r[0].startswith("tol=")):
            ok = [f for f in fixed if f[2] <= e]
            if ok:
                best = min(ok, key=lambda f: f[3])
                print(f"  {label}: error {e:.2e} in {w:.3f} s; the fastest fixed step as accurate, {best[0]}, "
                      f"takes {best[3]:.3f} s: ratio {w / best[3]:.2f}")
            else:
                print(f"  {label}: error {e:.2e} in {w:.3f} s; no fixed step here is as accurate")
        pictures[name] = rows
    if a.plot:
        _plot(pictures, Path(a.plot))
    os._exit(0)  # (skips an interpreter teardown that can crash after many FMU instances)


def _plot(pictures, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(pictures), figsize=(4.2 * len(pictures), 3.6), squeeze=False)
    for ax, (name, rows) in zip(axes[0], pictures.items()):
        for kind, marker, label in (("h=", "o-", "fixed step"), ("tol=", "s-", "by tolerance")):
            pts = sorted((r[3], r[2]) for r in rows if r[0].startswith(kind))
            if pts:
                ax.loglog(*zip(*pts), marker, label=label)
        ax.set_title(name)
        ax.set_xlabel("wall time of the stepping loop [s]")
        ax.set_ylabel("relative RMS error")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
