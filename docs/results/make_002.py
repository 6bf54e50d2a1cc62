"""Write docs/results/002.md: the 002 paper's designs, paper beside cosim.

    python docs/results/make_002.py [--cars 1,2,4,8,12] [--workers 2]

For every printed design (002 Tables 3, 4, 5): the critical speed from cosim's time-domain search
(single car, 3 s trials at the generated step, 2 workers) and from the eigenvalues of the monolithic
linear model of the same equations (tests/reference.py, written separately from the FMUs); J1 from
a co-simulated 1 mm step under one wheel and from the model's H2 norm; V_cr of trains of 1 to 12
cars from the model's eigenvalues.  Takes about 5 minutes on 2 cores (most of it the 8- and 12-car
eigenvalue searches).
"""
import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))
import reference as ref  # noqa: E402  (the independent monolithic model)

from cosim.logs import read  # noqa: E402
from cosim.review import metrics  # noqa: E402
from cosim.run import simulate  # noqa: E402
from cosim.studies import critical_speed  # noqa: E402
from cosim.vehicles import designs_002 as D  # noqa: E402
from cosim.vehicles import rail  # noqa: E402

KMH = 3.6
TABLE3 = ["S2@Q_py", "S2@Q_pz", "S2@Q_sx", "S2@Q_sz"] + [f"MS1@Q_{x}" for x in D.LOCATIONS]
ALL = ["S1-T4", "S2", "MS1", "S2-T5", "MS1-T5"]
# 002 Figs. 5-6 as printed in the text: V_cr [km/h] of 1 and 12 cars
PAPER_TRAINS = {"S2": (2846.0, 1727.7), "MS1": (3754.0, 1179.4), "S2-T5": (606.0, 582.1), "MS1-T5": (1675.9, 841.7)}


def eig_vcr(orch, lo=40.0, hi=420.0):
    """Lowest speed where the model's largest real part of the eigenvalues crosses zero [m/s]
    (a coarse grid: the 12-car models have over 1000 states)."""
    veh = ref.rail_vehicle_from_orchestration(orch)
    return ref.eigen_critical_speed(veh.state_matrix, lo, hi, tol=1e-5, points=24)


def cosim_vcr(layout, v_eig, tmp, workers):
    orch = rail.train_002(1, layout, stop_time=3.0)
    path = Path(tmp) / f"{layout.replace('@', '_')}.json"
    path.write_text(json.dumps(orch))
    res = critical_speed.search(path, 0.9 * v_eig, 1.1 * v_eig, points=3, workers=workers)
    return res.v_cr, len(res.trials)


def j1(layout, tmp):
    orch = rail.train_002(1, layout, speed=30.0, stop_time=8.0, vertical_step=1e-3)
    orch["log"] = {"signals": ["body.cog.z.*"], "decimation": 1}
    path = Path(tmp) / f"j1_{layout}.json"
    path.write_text(json.dumps(orch))
    log = read(simulate(path, output=Path(tmp) / f"j1_{layout}.mcap").log_path)
    got = metrics.h2_norm_from_step(log.time, log["body.cog.z.a"], 1e-3)
    try:
        want = ref.rail_vehicle_from_orchestration(orch).h2_norm(30.0, ("body", "z"), ("ws1", 1.0))
    except AssertionError:
        want = float("nan")
    return got, want


V_TS = 400.0 / KMH  # the speed of the paper's Fig. 6 c-d settling times [m/s]


def model_settling(layout, cars, speed=V_TS, T=80.0, dt=0.01):
    """The train's settling time in the model: the last car body's lateral displacement to stay
    within 2 % of its peak after 3 mm of the leading wheelset's (002's t_s of the impulse response)."""
    from scipy.linalg import expm

    veh = ref.rail_vehicle_from_orchestration(rail.train_002(cars, layout))
    pre = [f"c{k + 1:02d}_" if cars > 1 else "" for k in range(cars)]
    A = veh.state_matrix(speed)
    x = np.zeros(A.shape[0])
    x[veh.index[(pre[0] + "ws1", "y")]] = 0.003
    phi, rows = expm(A * dt), [veh.index[(q + "body", "y")] for q in pre]
    t = np.arange(0.0, T, dt)
    Y = np.empty((len(t), cars))
    for n in range(len(t)):
        Y[n] = x[rows]
        x = phi @ x
    return metrics.train_settling_time(t, Y)


def cosim_settling(layout, cars, tmp, speed=V_TS, T=25.0):
    orch = rail.train_002(cars, layout, speed=speed, stop_time=T)
    pre = [f"c{k + 1:02d}_" if cars > 1 else "" for k in range(cars)]
    orch["log"] = {"signals": [f"{q}body.cog.y.x" for q in pre], "decimation": 5}
    path = Path(tmp) / f"ts_{layout}_{cars}.json"
    path.write_text(json.dumps(orch))
    first = f"{pre[0]}ws1.y0=0.003"
    log = read(simulate(path, output=Path(tmp) / f"ts_{layout}_{cars}.mcap", sets=[first]).log_path)
    return metrics.train_settling_time(log.time, np.column_stack([log[f"{q}body.cog.y.x"] for q in pre]))


def pct(a, b):
    return "—" if a is None or b is None else f"{100 * (a / b - 1):+.1f} %"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cars", default="1,2,4,8,12")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--render", action="store_true", help="only write the page again from 002.json")
    ap.add_argument("-o", "--output", default=str(ROOT / "docs" / "results" / "002.md"))
    args = ap.parse_args()
    data_path = Path(args.output).with_suffix(".json")
    if not args.render:
        data_path.write_text(json.dumps(compute(args), indent=1) + "\n")
    Path(args.output).write_text(_document(**json.loads(data_path.read_text())))
    print(f"wrote {args.output} (numbers in {data_path})")


def compute(args) -> dict:
    """Every number of the page (kept in 002.json, so that the page can be written again)."""
    t_start = time.time()
    with tempfile.TemporaryDirectory() as tmp:
        base = eig_vcr(rail.train_002(1, "S1"))
        base_cosim, _ = cosim_vcr("S1", base, tmp, args.workers)
        rows = []
        for layout in ["S1"] + TABLE3 + ALL:
            v_eig = base if layout == "S1" else eig_vcr(rail.train_002(1, layout))
            v_co = base_cosim if layout == "S1" else cosim_vcr(layout, v_eig, tmp, args.workers)[0]
            rows.append((layout, v_eig, v_co))
            print(layout, v_eig, v_co, flush=True)
        j1_rows = [(lay, *j1(lay, tmp)) for lay in ("S1", "S2-T5", "MS1-T5")]
        settle = {lay: ([model_settling(lay, n) for n in (1, 2, 4, 8)],
                        [cosim_settling(lay, n, tmp) for n in (1, 2)]) for lay in ("S2-T5", "MS1-T5")}
        print("settling", settle, flush=True)
        j1_cars = {n: ref.rail_vehicle_from_orchestration(rail.train_002(n, "S2-T5")).h2_norm(
            30.0, ("c01_body" if n > 1 else "body", "z"), ("c01_ws1" if n > 1 else "ws1", 1.0)) for n in (1, 4, 12)}
        cars = [int(c) for c in args.cars.split(",")]
        trains = {}
        for layout in ("S1", "S2", "MS1", "S2-T5", "MS1-T5"):
            trains[layout] = [eig_vcr(rail.train_002(n, layout)) for n in cars]
            print(layout, trains[layout], flush=True)
    return {"rows": rows, "j1_rows": j1_rows, "trains": trains, "cars": cars, "base_cosim": base_cosim,
            "wall": time.time() - t_start, "settle": settle, "j1_cars": j1_cars,
            "date": time.strftime("%Y-%m-%d")}


def _document(rows, j1_rows, trains, cars, base_cosim, wall, settle, j1_cars, date):
    L = ["# The 002 paper's inerter designs: paper and cosim", "",
         f"Written by `python docs/results/make_002.py` on {date} "
         f"({platform.machine()}, Python {platform.python_version()}, {wall / 60:.0f} min; the numbers "
         "are in 002.json). "
         "cosim: the time-domain critical speed of the co-simulated car (`cosim critical-speed`, 3 s "
         "trials, 2 ms under `auto`, a 3 mm lateral disturbance of the leading wheelset, bracket ±10 % "
         "about the eigenvalue speed); model: the eigenvalues of the monolithic linear model of the "
         "same equations (`tests/reference.py`, written apart from the FMUs). Change: against the S1 "
         "car of the same model (paper: its Table 3 S1 entry at the same location, S1 with that "
         "location's damper optimised; cosim: the Table 2 car).", "",
         "## Critical speed, single car", "",
         "| design | where the paper prints it | paper V_cr km/h | paper change | cosim V_cr km/h | model km/h "
         "| cosim − model | cosim change |", "|---|---|---|---|---|---|---|---|"]
    for layout, v_eig, v_co in rows:
        d = D.DESIGNS.get(layout) or D.parse_layout(layout)
        loc = layout.split("@Q_")[1] if "@" in layout else None
        paper, paper_ref = d.v_cr_kmh, D.TABLE3_S1_KMH.get(loc) if loc else None
        L.append(f"| `{layout}` | {d.source} | {paper if paper else '—'} | {pct(paper, paper_ref)} | "
                 f"{v_co * KMH:.1f} | {v_eig * KMH:.1f} | {pct(v_co, v_eig)} | {pct(v_co, base_cosim)} |")
    L += ["", "## Comfort J1 (H2 norm, one wheel's vertical profile → car-body vertical velocity)", "",
          "| design | paper | model (Lyapunov) | cosim (1 mm step, 2 ms, 8 s) | cosim − model |",
          "|---|---|---|---|---|"]
    for layout, got, want in j1_rows:
        d = D.DESIGNS[layout]
        paper = {"S1": 12.4934}.get(layout, d.j1)
        L.append(f"| `{layout}` | {paper} | {want:.4f} | {got:.4f} | {pct(got, want)} |")
    L += ["", "## Critical speed of trains (model eigenvalues, km/h)", "",
          "| design | " + " | ".join(f"{n} car{'s' if n > 1 else ''}" for n in cars) + " | change 1 → "
          f"{cars[-1]} | paper 1 → 12 cars |", "|---|" + "---|" * (len(cars) + 2)]
    for layout, vs in trains.items():
        p = PAPER_TRAINS.get(layout)
        L.append(f"| `{layout}` | " + " | ".join("—" if v is None else f"{v * KMH:.1f}" for v in vs)
                 + f" | {pct(vs[-1], vs[0])} | " + (f"{p[0]} → {p[1]} ({pct(p[1], p[0])})" if p else "—") + " |")
    L += ["", "## Settling time at 400 km/h against the number of cars (s)", "",
          "The train's t_s: the last car body's lateral displacement to stay within 2 % of its peak "
          "after a 3 mm lateral displacement of the leading wheelset (the paper: \"the impulse "
          "response\", output not named).", "",
          "| design | model 1 / 2 / 4 / 8 cars | cosim 1 / 2 cars | paper 1 → 12 cars (Fig. 6 c–d) |",
          "|---|---|---|---|"]
    for layout, (model, co) in settle.items():  # noqa: B007
        paper = {"S2-T5": "9.9 → 28.5", "MS1-T5": "2.5 → 8.0"}[layout]
        L.append(f"| `{layout}` | {' / '.join(f'{v:.2f}' for v in model)} | {' / '.join(f'{v:.2f}' for v in co)} "
                 f"| {paper} |")
    L += ["", "J1 of car 1 against the number of cars (model, `S2-T5`): "
          + ", ".join(f"{n} car{'s' if int(n) > 1 else ''} {v:.5f}" for n, v in j1_cars.items())
          + " (the paper, Fig. 6 e–f: independent of the number of cars)."]
    L += ["", "## Where cosim and the paper differ, and why", "", *DIFFERENCES]
    return "\n".join(L) + "\n"


DIFFERENCES = [
    "- **The S1 car is faster here.** 382 km/h (time domain and model alike) against the paper's "
    "Table 3 S1 entries of 300–342 km/h, each with that location's damper optimised: 12–27 % above. "
    "The choice that moves it most is the primary longitudinal stiffness: K_px = 9e5 N/m at each "
    "axlebox (primary yaw stiffness 1.8 MN·m/rad); 9e5 N/m per wheelset gives 233 km/h. The paper "
    "prints no bogie-centre distance, car length or heights: 9.5 m and 25 m (Manchester benchmark) "
    "are taken, each moving V_cr by less than 1 %. So every change is given against this model's own "
    "S1 car, beside the paper's against its S1.",
    "- **S2 at the lateral and longitudinal locations raises V_cr, as in the paper,** Q_sx most "
    "(+42 % here, +27 % in the paper), then Q_py (+8.3 % here, +8.0 %).",
    "- **The vertical locations do not move V_cr here** (S2 or MS1 at Q_pz or Q_sz: within 0.1 %), "
    "where the paper finds +16 % (Q_pz) and +22 % (Q_sz). In this linear model the vertical, roll "
    "and pitch motions do not enter the lateral–yaw hunting modes (the creep forces lie in the "
    "track plane and the car is symmetric), so no vertical element can change V_cr; the paper's "
    "AutoSim model couples them. The rank of the four S2 cells is therefore Q_sx > Q_py > Q_pz ≈ "
    "Q_sz here against Q_sx > Q_sz > Q_pz > Q_py in the paper.",
    "- **MS1 at Q_sy with eq. 3's circuit agrees in absolute terms** (about 592 km/h here, 596 in the "
    "paper); against each model's S1 the gain is +55 % here and +74 % there, the paper's S1 being slower.",
    "- **The all-location optimisations (Tables 4 and 5) do not carry over.** They were tuned on the "
    "paper's model: 1413–3754 km/h there, 590–1017 km/h here, and Table 5's S2 is faster here than "
    "Table 4's (the paper: 606 against 2846 km/h). An optimum of one model is not an optimum of another; "
    "`cosim optimize` with V_cr as the objective can retune them on this one.",
    "- **J1 reproduces the paper where the vertical model is the same**: 12.4934 (Table 2) and 7.1107 "
    "(Table 5's S2) to five digits, which fixes the definition (one wheel's vertical profile to the car "
    "body's vertical velocity) and says the vertical parameters are the paper's. Table 5's MS1 gives "
    "about 17 here against the paper's 3.05. Its printed secondary vertical unit alone has c_m = 95.7 kNs/m "
    "in parallel with the spring (24× Table 2's C_sz) and its circuit adds about 29 kNs/m at low "
    "frequency (K_m/(R_a + Z_e(0))); with that the body follows the bogie and J1 rises above S1's. "
    "The paper's 3.05 cannot come from these numbers in the layout of its Fig. 3(d); we have not found "
    "which of them the text misprints.",
    "- **A cell the paper does not parameterise**, S3 at Q_sx (the paper: 197 km/h after optimisation): "
    "`cosim optimize orchestrations/optimize_002_S3_sx.json -j 2` (V_cr the objective, c ≤ 100 kNs/m, "
    "b ≤ 5000 kg, 33 critical-speed searches in 11.5 min on 2 workers, 2026-12-17) finds 60.08 m/s = "
    "216 km/h at c = 30.1 kNs/m, b = 4703 kg, from 45.7 m/s at the starting design (90 kNs/m, 1000 kg): "
    "like the paper's, S3 there is far below S1 (382 km/h here, 304 there).",
    "- **Trains.** V_cr falls with the number of cars here too, but by 0.3–1.7 % from 1 to 12 cars "
    "against 4 % (Table 5's S2) and 50 % (Table 5's MS1) in the paper; the settling time rises with "
    "the number of cars in both, less here; J1 does not depend on the number of cars in either "
    "(the couplers are lateral).",
]


if __name__ == "__main__":
    main()
