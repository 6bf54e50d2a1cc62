"""cosim optimize on the 001 quarter car: minimise RMS body acceleration over (b, c) with peak
suspension deflection ≤ 0.11 m, checked against a direct grid over the monolithic model."""
import json

import numpy as np

import reference
from conftest import ORCH, cosim_cli
from cosim.log import read

MS, MU, K, KT = 317.5, 45.4, 22000.0, 192000.0
STOP, LIMIT = 1.5, 0.11


def monolithic(b, c):
    t = np.arange(0.0, STOP + 5e-4, 1e-3)
    acc, defl = reference.parallel(MS, MU, K, c, b, KT, 0.1, t)
    return np.sqrt(np.mean(acc ** 2)), np.abs(defl).max()


def test_optimum_meets_the_constraint_and_matches_a_monolithic_grid(tmp_path, built_fmus):
    opt = tmp_path / "opt.json"
    # b ≤ 10 kg keeps Gauss-Seidel with linear prediction stable (limit about 13 kg, README: Masters)
    opt.write_text(json.dumps({
        "description": "test", "orchestration": str(ORCH / "quarter_car_parallel_inerter.json"),
        "set": {"stop_time": STOP, "algorithm.extrapolation": 1},
        "parameters": {"strut.b": [0, 10], "strut.c": [500, 4000]},
        "objective": {"name": "rms_acc", "fn": "rms", "signal": "body.top.z.a"},
        "constraints": [{"name": "peak_defl", "fn": "peak", "signal": "strut.deflection", "max": LIMIT}],
        "optimizer": {"maxiter": 6, "popsize": 6, "seed": 3, "tol": 1e-4}}))
    out = tmp_path / "out"
    r = cosim_cli("optimize", opt, "-o", out, "--no-progress")
    assert r.returncode == 0, r.stderr + r.stdout
    best = json.loads((out / "best.json").read_text())
    b, c = best["instances"]["strut"]["parameters"]["b"], best["instances"]["strut"]["parameters"]["c"]

    # independent check: the constrained optimum of the monolithic model on a fine grid
    grid = [(monolithic(bb, cc), bb, cc) for bb in np.arange(0.0, 10.01, 1.0) for cc in np.arange(500.0, 4001.0, 25.0)]
    feasible = [(f, bb, cc) for (f, g), bb, cc in grid if g <= LIMIT]
    f_star = min(feasible)[0]
    f_best, g_best = monolithic(b, c)
    assert g_best <= LIMIT * 1.002  # the optimum meets the constraint (co-simulation error allowed)
    assert f_best <= f_star * 1.02, (f_best, f_star, b, c)
    f_default, g_default = monolithic(6.0, 1500.0)
    assert g_default > LIMIT  # the constraint is active: the default violates it

    progress = [json.loads(line) for line in (out / "progress.jsonl").read_text().splitlines()]
    assert "default" in progress[0] and progress[-1]["evaluations"] > 20

    # the written design is a runnable orchestration that reproduces the reported metric
    log = tmp_path / "best.mcap"
    r = cosim_cli("run", out / "best.json", "-o", log, "-q")
    assert r.returncode == 0, r.stderr
    acc = read(log)["body.top.z.a"]
    assert abs(np.sqrt(np.mean(acc ** 2)) - f_best) / f_best < 2e-3


def test_bad_optimisation_file_is_one_line(tmp_path, built_fmus):
    opt = tmp_path / "opt.json"
    opt.write_text(json.dumps({"orchestration": str(ORCH / "quarter_car_parallel_inerter.json"),
                               "parameters": {"strut.c": [4000, 500]},
                               "objective": {"name": "rms_acc", "fn": "rms", "signal": "body.top.z.a"}}))
    r = cosim_cli("optimize", opt)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "opt.json: parameters.strut.c: expected [low, high] with low < high" in r.stderr
    opt.write_text(json.dumps({"orchestration": str(ORCH / "quarter_car_parallel_inerter.json"),
                               "parameters": {"strut.c": [500, 4000]},
                               "objective": {"name": "rms_acc", "fn": "rms", "signal": "body.top.z.a"},
                               "constraints": [{"name": "d", "fn": "peak", "signal": "strut.deflection"}]}))
    r = cosim_cli("optimize", opt)
    assert r.returncode == 2 and "constraints[0]: expected a numeric bound" in r.stderr
