"""The flagship job: the 001 and 004 quarter cars run and tabulated (ride, suspension travel, road holding)."""
from __future__ import annotations

from pathlib import Path

from cosim.logs import read
from cosim.review import analysis


# the 001 paper's Table 2 (step input), RMS sprung-mass acceleration [m/s²]
PAPER_RMS = {"quarter_car_passive": 2.0046, "quarter_car_parallel_inerter": 1.9640, "quarter_car_skyhook": 1.7176,
             "quarter_car_cvd": 1.5973, "quarter_car_active": 1.4484}
# (label, orchestration, --set overrides, label of the run it is compared with)
FLAGSHIP = [
    ("001 passive (S1)", "quarter_car_passive", [], "001 passive (S1)"),
    ("001 parallel inerter b=6 kg", "quarter_car_parallel_inerter", [], "001 passive (S1)"),
    ("001 two-state skyhook", "quarter_car_skyhook", [], "001 passive (S1)"),
    ("001 CVD (LQ gains)", "quarter_car_cvd", [], "001 passive (S1)"),
    ("001 active (LQ gains)", "quarter_car_active", [], "001 passive (S1)"),
    ("004 conventional (k2 || c)", "quarter_car_series_inerter", ["strut.network=S1"], "004 conventional (k2 || c)"),
    ("004 inerter in series", "quarter_car_series_inerter", [], "004 conventional (k2 || c)"),
]


ALGORITHM = {"auto": "auto (Gauss-Seidel, impedance coupling)"}


def _own_log(path: Path) -> None:
    """``path`` is free, or a cosim log a new flagship run may replace (one line otherwise)."""
    from cosim.errors import CosimError
    from cosim.logs import stream

    if not path.exists() and not path.is_symlink():
        return
    try:
        if path.is_symlink() or not path.is_file():
            raise CosimError("not a regular file")
        stream(path)
    except CosimError:
        raise CosimError(f"{path}: exists and is not a cosim log; the flagship writes its log there: move it "
                         f"away or give another --out") from None


def flagship(out: Path, folder: Path) -> str:
    """Run the quarter-car orchestrations of the 001 and 004 papers and tabulate ride and road holding."""
    from cosim.run import simulate

    rows, rms_of, grids = [], {}, set()
    stems = [name + ("_" + "_".join(x.split("=")[1] for x in sets) if sets else "") for _, name, sets, _ in FLAGSHIP]
    for stem in stems:  # a log is replaced only by a new one of the same run: never a file of another kind
        _own_log(out / f"{stem}.mcap")
    for (label, name, sets, _), stem in zip(FLAGSHIP, stems):
        res = simulate(folder / f"{name}.json", output=out / f"{stem}.mcap", sets=sets)
        o = res.orchestration
        grids.add((o.stop_time - o.start_time, o.step_size, o.algorithm, o.extrapolation))
        d = read(res.log_path)
        rms_of[label] = analysis.rms(d["body.top.z.a"])
        rows.append((label, rms_of[label], analysis.peak(d["strut.deflection"]), analysis.rms(d["tyre.load"]),
                     PAPER_RMS.get(name) if not sets else None, res.log_path, res.stats))
    how = "; ".join(f"{T:g} s, h = {1e3 * h:g} ms, {ALGORITHM.get(a, a)} with extrapolation order {k}"
                    for T, h, a, k in sorted(grids))
    lines = [f"Quarter cars on a 0.1 m road step, {how}", "",
             f"{'run':30s} {'RMS body acc':>13s} {'change':>8s} {'paper 001':>10s} "
             f"{'peak defl.':>11s} {'RMS tyre load':>14s} {'µs/step':>8s}",
             f"{'':30s} {'[m/s²]':>13s} {'[%]':>8s} {'[m/s²]':>10s} {'[m]':>11s} {'[N]':>14s}"]
    for (label, a, dfl, tl, paper, _, st), (_, _, _, base) in zip(rows, FLAGSHIP):
        chg = 100 * (a - rms_of[base]) / rms_of[base]
        lines.append(f"{label:30s} {a:13.4f} {chg:+8.2f} {format(paper, '.4f') if paper else '–':>10} {dfl:11.4f} "
                     f"{tl:14.1f} {st.us_per_step:8.1f}")
    lines += ["", "change: against the first run of the same paper; paper 001: its Table 2 (step input).",
              "001 prints no CVD or active gains: cosim design lq's (weights chosen for the active row).",
              "004 prints no damper or inertance: c = 4000 N·s/m, b = 100 kg (orchestration description).",
              "logs: " + ", ".join(str(r[5]) for r in rows)]
    return "\n".join(lines)
