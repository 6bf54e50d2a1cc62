"""Runs by tolerance (cosim.execution.stepcontrol): error-controlled communication steps, against the
monolithic models of the same equations (tests/reference.py) and the runs' own invariants."""
import json

import numpy as np
import pytest

import reference as ref
from conftest import ORCH, cosim_cli
from cosim.errors import SimulationStopped
from cosim.execution.stepcontrol import DEFAULT_TOLERANCE
from cosim.logs import read
from cosim.review import analysis
from cosim.run import simulate
from cosim.tracks import road


def quarter_car(b: float):
    """The 001 quarter car (passive S1 for b = 0, else S2 with inerter b [kg]) and its parameters."""
    raw = json.loads((ORCH / "quarter_car_passive.json").read_text())
    p = {i: s["parameters"] for i, s in raw["instances"].items()}
    sets = [f"strut.b={b}", f"strut.network={'S2' if b else 'S1'}"]
    return raw, sets, (p["body"]["m"], p["wheel"]["m"], p["strut"]["k"], p["strut"]["c"], b, p["tyre"]["k"])


def time_rms(t, x):
    x2 = np.asarray(x) ** 2
    return np.sqrt(np.sum(0.5 * (x2[1:] + x2[:-1]) * np.diff(t)) / (t[-1] - t[0]))


def quarter_car_by_tolerance(b: float, tmp_path, **options):
    """The 001 quarter car with inerter b run at the default tolerance: (result, log, relative error of its
    RMS body acceleration over time against the monolithic model's)."""
    _, sets, p = quarter_car(b)
    res = simulate(ORCH / "quarter_car_passive.json", output=tmp_path / "q.mcap", sets=sets,
                   tolerance=DEFAULT_TOLERANCE, **options)
    log = read(res.log_path)
    t_ref = np.linspace(0.0, 5.0, 200001)
    acc_ref, _ = ref.parallel(*p, 0.1, t_ref)
    return res, log, abs(time_rms(log.time, log["body.top.z.a"]) / time_rms(t_ref, acc_ref) - 1.0)


@pytest.mark.parametrize("b", [0.0, 6.0, 320.0])
def test_quarter_cars_of_001_by_tolerance_match_the_monolithic_model_in_a_third_of_the_steps(b, tmp_path,
                                                                                              built_fmus):
    """The step road at the default tolerance: RMS body acceleration (over time: the steps are uneven)
    within 0.5 % of the monolithic model, in at most a third of the 5000 steps of fixed 1 ms."""
    res, log, err = quarter_car_by_tolerance(b, tmp_path)
    assert err < 0.005, f"RMS body acceleration off by {100 * err:.3f} %"
    assert res.stats.steps <= 5000 / 3
    assert log.time[-1] == 5.0 and np.all(np.diff(log.time) > 0)
    h = log["master.h"][1:]
    assert np.allclose(np.diff(log.time), h)  # every accepted step is logged, with its length
    assert h.max() / h.min() > 10  # small at the step, large once nothing moves fast


def test_a_log_interval_gives_a_uniform_log_under_fixed_steps_and_by_tolerance(tmp_path, built_fmus):
    """--log-interval 10 ms: fixed 1 ms steps log every 10th point (the same values); by tolerance the
    steps land on every 10 ms point, and the uniform log's RMS is the monolithic model's within 0.5 %."""
    _, sets, p = quarter_car(6.0)
    q = ORCH / "quarter_car_passive.json"
    every = read(simulate(q, output=tmp_path / "all.mcap", sets=sets).log_path)
    tenth = read(simulate(q, output=tmp_path / "ten.mcap", sets=sets, log_interval=0.01).log_path)
    np.testing.assert_array_equal(tenth.time, every.time[::10])
    np.testing.assert_array_equal(tenth["body.top.z.a"], every["body.top.z.a"][::10])
    res = simulate(q, output=tmp_path / "tol.mcap", sets=sets, tolerance=DEFAULT_TOLERANCE, log_interval=0.01)
    log = read(res.log_path)
    np.testing.assert_allclose(log.time, np.linspace(0.0, 5.0, 501), rtol=0, atol=1e-12)
    assert res.stats.steps > 500 and log["master.h"][1:].max() <= 0.01 * (1 + 1e-9)
    t_ref = np.linspace(0.0, 5.0, 200001)
    acc_ref, _ = ref.parallel(*p, 0.1, t_ref)
    acc_at = np.interp(log.time, t_ref, acc_ref)
    assert abs(time_rms(log.time, log["body.top.z.a"]) / time_rms(log.time, acc_at) - 1.0) < 0.005
    r = cosim_cli("run", q, "--log-interval", "0.0015", "-o", tmp_path / "x.mcap")
    assert r.returncode == 2 and "log.interval: 0.0015 s is not a whole number of steps of 0.001 s" in r.stderr


def test_changing_the_step_often_leaves_no_drift_between_the_strut_and_the_bodies(tmp_path, built_fmus):
    """Kyllingstad (arXiv 2512.13845): units integrating the same relative motion drift apart when h
    changes.  The series-inerter strut takes its terminals' x, v, a, so over hundreds of step changes its
    deflection is the bodies' positions' difference, and its peak and final value the monolithic model's."""
    raw = json.loads((ORCH / "quarter_car_series_inerter.json").read_text())
    p = {i: s["parameters"] for i, s in raw["instances"].items()}
    res = simulate(ORCH / "quarter_car_series_inerter.json", output=tmp_path / "s.mcap", tolerance=1e-4)
    log = read(res.log_path)
    changes = int(np.sum(np.abs(np.diff(log["master.h"][1:])) > 1e-12))
    assert changes >= 20, changes  # each by a factor of 1.5 or more (the controller's dead band)
    defl = log["strut.deflection"]
    np.testing.assert_allclose(defl, log["body.bottom.z.x"] - log["wheel.top.z.x"], rtol=0, atol=1e-12)
    t_ref = np.linspace(0.0, float(raw["stop_time"]), 100001)
    _, defl_ref = ref.series(p["body"]["m"], p["wheel"]["m"], p["strut"]["k"], p["strut"]["c"], p["strut"]["b"],
                             p["tyre"]["k"], 0.1, t_ref)
    assert abs(np.max(np.abs(defl)) / np.max(np.abs(defl_ref)) - 1.0) < 0.005
    last = log.time >= log.time[-1] - 1.0  # a drift would offset the mean of the last second
    mean, mean_ref = analysis.time_mean(defl[last], log.time[last]), np.mean(defl_ref[t_ref >= t_ref[-1] - 1.0])
    assert abs(mean - mean_ref) < 0.005 * np.max(np.abs(defl_ref))


def test_a_road_step_is_a_step_boundary(tmp_path, built_fmus):
    """A step 10 m down the road (t = 0.5 s at 20 m/s): a communication point lands on it, the tyre is not
    given the new height before it, and the response is the monolithic model's, delayed."""
    raw, sets, p = quarter_car(0.0)
    track = road.step(0.1, at=10.0, length=500.0).write(tmp_path / "step10.csv")
    raw["track"]["file"] = str(track)
    path = tmp_path / "q.json"
    path.write_text(json.dumps(raw))
    log = read(simulate(path, output=tmp_path / "q.mcap", tolerance=DEFAULT_TOLERANCE).log_path)
    t = log.time
    assert 0.5 in t
    before = t < 0.5
    assert np.all(log["tyre.top.z.F"][before] == 0.0)  # nothing moved before the step
    assert log["tyre.top.z.F"][t == 0.5][0] == pytest.approx(0.1 * p[5])  # the point on it sees the new road
    t_ref = np.linspace(0.0, 4.5, 180001)
    acc_ref, _ = ref.parallel(*p, 0.1, t_ref)
    after = t >= 0.5
    err = abs(time_rms(t[after], log["body.top.z.a"][after]) / time_rms(t_ref, acc_ref) - 1.0)
    assert err < 0.005, f"{100 * err:.3f} %"


def test_a_rejected_step_is_redone_from_exactly_the_state_it_started_from(built_fmus):
    """save, step, restore, step again: the second attempt gives every signal bit for bit."""
    from cosim import orchestration
    from cosim.execution import Execution
    from cosim.run import instantiate, track_source
    from cosim.coupling.sources import ExternalInputs, TimeSource

    orch = orchestration.load(ORCH / "quarter_car_parallel_inerter.json", tolerance=1e-3)
    instances = instantiate(orch)
    try:
        ex = Execution(orch, instances, ExternalInputs(track_source(orch), TimeSource(orch.source_inputs)))
        alg, buf = ex.algorithm, ex.system.buf
        alg.initialise()
        for obs in alg.observers():
            obs.started(ex)
        for k in range(5):  # some history first
            alg.try_step(k * 1e-3, 1e-3, False)
            alg.accept((k + 1) * 1e-3, False)
        start = buf.copy()
        saved = alg.save()
        e1 = alg.try_step(5e-3, 4e-3, False)
        first = buf.copy()
        alg.restore(saved)
        np.testing.assert_array_equal(buf, start)
        e2 = alg.try_step(5e-3, 4e-3, False)
        alg.discard(saved)
        np.testing.assert_array_equal(buf, first)
        assert e1 == e2 and not np.array_equal(first, start)
    finally:
        for f in instances.values():
            f.abandon()


def test_002_s1_by_tolerance_completes_where_its_fixed_4_ms_diverges(tmp_path, built_fmus):
    """100 m/s, the leading wheelset displaced 3 mm: fixed 4 ms runs away (the energy monitor flags it, and
    the wheelsets' lateral motion grows to metres or beyond 1e100); by tolerance from a first and largest
    step of 8 ms every wheelset's lateral peak is within 1 % of the monolithic 31-DOF model."""
    from cosim.vehicles import rail as vehicles

    orch = vehicles.train_002(cars=1, layout="S1", speed=100.0, stop_time=3.0)
    orch["log"] = {"signals": ["*.cog.*"]}
    path = tmp_path / "s1.json"
    path.write_text(json.dumps(orch))
    try:
        fixed = simulate(path, output=tmp_path / "fixed.mcap", sets=["ws1.y0=0.003"], step_size=0.004)
        assert fixed.stats.energy_warnings and np.max(np.abs(read(fixed.log_path)["ws1.cog.y.x"])) > 1.0
    except SimulationStopped:
        pass
    res = simulate(path, output=tmp_path / "s1.mcap", sets=["ws1.y0=0.003"], tolerance=DEFAULT_TOLERANCE,
                   step_size=0.008, max_step=0.008)
    log = read(res.log_path)
    veh = ref.rail_vehicle_from_orchestration(orch)
    t_ref = np.arange(0.0, 3.0 + 1e-9, 2.5e-4)
    q = veh.response(100.0, {("ws1", "y"): 0.003}, t_ref)
    for w in ("ws1", "ws2", "ws3", "ws4"):
        got, want = np.max(np.abs(log[f"{w}.cog.y.x"])), np.max(np.abs(q[:, veh.index[(w, "y")]]))
        assert abs(got / want - 1.0) < 0.01, w
    assert not res.stats.energy_warnings


def test_a_run_by_tolerance_says_what_the_controller_did(tmp_path, built_fmus):
    out = tmp_path / "q.mcap"
    r = cosim_cli("run", ORCH / "quarter_car_passive.json", "--tolerance", "1e-3", "--stop-time", "1",
                  "-o", out, "--json")
    assert r.returncode == 0, r.stderr
    sc = json.loads(r.stdout)["step_control"]
    log = read(out)
    assert sc["steps"] == len(log.time) - 1 and sc["tolerance"] == 1e-3
    assert sc["h_min_s"] == pytest.approx(log["master.h"][1:].min())
    assert sc["max_error"] == pytest.approx(log["master.step_error"][1:].max())
    assert json.loads(log.metadata["run"]["step_control"])["rejected"] == sc["rejected"]
    r = cosim_cli("run", ORCH / "quarter_car_passive.json", "--tolerance", "1e-3", "--stop-time", "1", "--no-log")
    assert "step control: tolerance 0.001" in r.stdout


def test_an_algorithm_without_an_error_estimate_refuses_a_tolerance_in_one_line(tmp_path, monkeypatch,
                                                                                  built_fmus):
    from cosim.errors import CosimError
    from cosim.execution import algorithms
    from cosim.execution.algorithms.explicit import Jacobi

    class Blind(Jacobi):  # a plugin that does not estimate its step error
        name, adaptive = "test-blind", False

    monkeypatch.setitem(algorithms._REGISTRY, Blind.name, Blind)
    with pytest.raises(CosimError) as e:
        simulate(ORCH / "quarter_car_passive.json", output=tmp_path / "x.mcap", algorithm="test-blind",
                 tolerance=1e-3)
    assert "step.tolerance" in str(e.value) and "does not estimate its step error" in str(e.value)
    assert "implicit" in str(e.value)  # the algorithms that do are named
    assert not (tmp_path / "x.mcap").exists()


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel", "implicit"])
def test_every_builtin_algorithm_runs_by_tolerance(algorithm, tmp_path, built_fmus):
    """The 001 quarter car with b = 6 kg (jacobi is stable with its inerter loop for this b): RMS body
    acceleration within 0.5 % of the monolithic model."""
    res, _, err = quarter_car_by_tolerance(6.0, tmp_path, algorithm=algorithm)
    assert err < 0.005, f"{algorithm}: {100 * err:.3f} %"
    assert res.stats.steps < 5000


def test_a_bad_step_object_is_one_line_naming_its_key(tmp_path, built_fmus):
    raw = json.loads((ORCH / "quarter_car_passive.json").read_text())
    del raw["step_size"]
    for step, key in (({"tolerance": 1e-3, "min": 0.1, "max": 0.01}, "step.min"),
                      ({"tolerance": -1}, "step.tolerance"), ({"tolerance": 1e-3, "initial": 1.0}, "step.initial"),
                      ({"tolerance": 1e-3, "h": 1}, "step")):
        raw["step"] = step
        p = tmp_path / "o.json"
        p.write_text(json.dumps(raw))
        r = cosim_cli("run", p, "--no-log")
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert key in r.stderr, (key, r.stderr)
    del raw["step"]
    p.write_text(json.dumps(raw))
    r = cosim_cli("run", p, "--no-log")
    assert r.returncode == 2 and "expected step_size" in r.stderr


def test_an_fmu_that_cannot_vary_its_step_pins_the_run_to_fixed_steps(tmp_path, c_fmu_files, built_fmus):
    from test_c_fmus import orchestration

    p = orchestration(tmp_path, c_fmu_files, "auto")
    r = cosim_cli("run", p, "--tolerance", "1e-3", "-o", tmp_path / "pinned.mcap")
    assert r.returncode == 0, r.stderr
    assert "tolerance ignored: lag cannot change its step size" in r.stdout
    log = read(tmp_path / "pinned.mcap")
    assert np.allclose(np.diff(log.time), 1e-3)


def test_review_metrics_of_a_variable_step_log_match_a_fixed_grid_log_of_the_same_run(tmp_path, built_fmus):
    """Every metric over time (RMS, weighted RMS, settling, H2 from the step, modes, FRF) on the uneven log
    of a tight tolerance and on a fine fixed grid: within 0.5 %."""
    from cosim.review import logmetrics

    logs = {}
    for name, kw in (("fixed", dict(step_size=2.5e-4)), ("tol", dict(tolerance=1e-4))):
        logs[name] = read(simulate(ORCH / "quarter_car_passive.json", output=tmp_path / f"{name}.mcap", **kw).log_path)
    assert not analysis.is_uniform(logs["tol"].time) and analysis.is_uniform(logs["fixed"].time)
    specs = ["rms:body.top.z.a", "iso2631_wk:body.top.z.a", "peak:strut.deflection",
             "working_space_rms:strut.deflection", "settling_time:body.top.z.x", "h2_step:body.top.z.a@step=0.1",
             "dynamic_tyre_load:tyre.load"]
    for spec in specs:
        a, b = (logmetrics.evaluate(logmetrics.parse(spec), logs[k])["value"] for k in ("fixed", "tol"))
        assert b == pytest.approx(a, rel=0.005), spec
    modes = {k: analysis.identify_modes(d.time, np.column_stack([d["body.top.z.v"], d["wheel.top.z.v"]]))
             for k, d in logs.items()}
    for m in modes["fixed"]:
        near = min(modes["tol"], key=lambda q: abs(q["frequency_hz"] - m["frequency_hz"]))
        assert near["frequency_hz"] == pytest.approx(m["frequency_hz"], rel=0.005)
        assert near["damping_ratio"] == pytest.approx(m["damping_ratio"], rel=0.005)
    # the realisation's cost grows as N³: the fixed grid's reference taken at 1 ms (every 4th point; 2 s
    # against 120 s for the whole 0.25 ms record, the same pole to 1e-6)
    fixed, tol = logs["fixed"], logs["tol"]
    sigma = {"fixed": analysis.poles(fixed.time[::4], fixed["body.top.z.v"][::4])[0].real,
             "tol": analysis.poles(tol.time, tol["body.top.z.v"])[0].real}
    assert sigma["tol"] == pytest.approx(sigma["fixed"], rel=0.005)


def test_a_batch_by_tolerance_runs_every_run_by_it_and_its_rms_is_over_time(tmp_path, built_fmus):
    """cosim batch --tolerance: each run of the b sweep takes steps by tolerance (its log says so), and the
    summary's RMS body acceleration is the time-weighted one of that uneven log."""
    spec = json.loads((ORCH / "batch_quarter_car_inerter.json").read_text())
    spec["orchestration"] = str(ORCH / spec["orchestration"])
    spec.update(grid={"strut.b": [0, 320]}, set={"stop_time": 1.0}, log="all")
    p = tmp_path / "b.json"
    p.write_text(json.dumps(spec))
    r = cosim_cli("batch", p, "--tolerance", "1e-3", "-o", tmp_path / "out", "-j", "1", "--no-progress")
    assert r.returncode == 0, r.stderr
    import csv

    rows = list(csv.DictReader((tmp_path / "out" / "summary.csv").open()))
    assert len(rows) == 2
    for row in rows:
        log = read(tmp_path / "out" / row["log"])
        assert json.loads(log.metadata["run"]["step_control"])["tolerance"] == 1e-3
        assert not analysis.is_uniform(log.time)
        assert float(row["rms_body_acc"]) == pytest.approx(time_rms(log.time, log["body.top.z.a"]), rel=1e-9)
