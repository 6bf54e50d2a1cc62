"""Rail vehicles: wheelset and contact FMUs, critical speed, the 002 car and trains, rail tracks.

References: the Klingel formula; eigenvalues of the two-DOF wheelset and of a monolithic
linear model of the car (tests/reference.py, written from the equations, not from the FMUs).
"""
import json

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.integrate import quad

import reference as ref
from conftest import ORCH, cosim_cli
from cosim.studies import critical_speed
from cosim.tracks import rail as rail_track
from cosim.vehicles import rail as vehicles
from cosim.logs import read
from cosim.run import simulate


def _write(tmp_path, orch, name="o.json"):
    p = tmp_path / name
    p.write_text(json.dumps(orch))
    return p


def test_free_wheelset_oscillates_with_the_klingel_wavelength(built_fmus, tmp_path):
    """A wheelset on its contact, no suspension, at 10 m/s: kinematic oscillation."""
    orch = vehicles.restrained_wheelset(speed=10.0, kx=0.0, ky=0.0)
    orch["stop_time"], orch["step_size"] = 7.0, 5e-4
    res = simulate(_write(tmp_path, orch), output=tmp_path / "k.mcap", sets=["wheelset.y0=0.002"])
    log = read(res.log_path)
    t, y = log.time, log["wheelset.cog.y.x"]
    i = np.nonzero(np.signbit(y[1:]) != np.signbit(y[:-1]))[0]
    tc = t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])  # interpolated zero crossings
    assert len(tc) >= 4
    wavelength = 10.0 * 2.0 * np.mean(np.diff(tc))
    p = orch["instances"]["contact"]["parameters"]
    klingel = 2 * np.pi * np.sqrt(p["r0"] * p["a"] / p["lambda"])
    assert wavelength == pytest.approx(klingel, rel=0.02)


@pytest.mark.parametrize("kx,ky,c", [(4e5, 2e5, 0.0), (2e5, 1e5, 0.0), (1e6, 5e5, 2e3)])
def test_restrained_wheelset_critical_speed_matches_eigenvalues(built_fmus, tmp_path, kx, ky, c):
    orch = vehicles.restrained_wheelset(kx=kx, ky=ky, cx=c, cy=c)
    path = _write(tmp_path, orch)
    w, k = orch["instances"]["wheelset"]["parameters"], orch["instances"]["contact"]["parameters"]
    A = lambda V: ref.wheelset_hunting_matrix(V, w["m"], w["Izz"], k["f11"], k["f33"], k["lambda"],  # noqa: E731
                                              k["r0"], k["a"], w["b1"], kx, ky, c, c)
    v_eig = ref.eigen_critical_speed(A, 5.0, 400.0)
    res = critical_speed.search(path, 0.5 * v_eig, 1.6 * v_eig, points=3, bracket=0.005, workers=2)
    assert res.status == "found"
    assert res.v_cr == pytest.approx(v_eig, rel=0.02)
    assert res.sigma_below < 0.0 < res.sigma_above


@pytest.mark.parametrize("cars,stop", [(1, 1.0), (2, 0.5)])
def test_002_car_and_train_match_the_monolithic_linear_model(built_fmus, tmp_path, cars, stop):
    """The co-simulated 31-DOF car (and two coupled cars) against the same equations assembled in
    one state matrix: free response to a lateral displacement of the leading wheelset."""
    orch = vehicles.train_002(cars=cars, layout="S1", speed=80.0, stop_time=stop, step_size=2.5e-4)
    orch["log"] = {"signals": ["*.cog.*"]}
    p = "c01_" if cars > 1 else ""
    res = simulate(_write(tmp_path, orch), output=tmp_path / "car.mcap", sets=[f"{p}ws1.y0=0.003"])
    log = read(res.log_path)
    veh = ref.rail_vehicle_from_orchestration(orch)
    assert len(veh.mass) == 31 * cars
    q = veh.response(80.0, {(f"{p}ws1", "y"): 0.003}, log.time)
    checks = [(f"{p}ws1", "y"), (f"{p}ws2", "yaw"), (f"{p}ws4", "y"), (f"{p}bogie1", "yaw"), (f"{p}body", "y"),
              (f"{p}body", "roll"), (f"{p}bogie2", "y")]
    if cars > 1:
        checks += [("c02_body", "y"), ("c02_body", "yaw")]
    for body, coord in checks:
        got = log[f"{body}.cog.{coord}.x"]
        want = q[:, veh.index[(body, coord)]]
        scale = np.max(np.abs(want))
        assert scale > 0.0
        assert np.max(np.abs(got - want)) < 0.03 * scale, f"{body}.{coord}"


def test_rail_spectra_have_the_published_variance():
    """The synthesised profile's variance equals the PSD integrated over its wavelength band."""
    band = (3.0, 120.0)
    w_lo, w_hi = 2 * np.pi / band[1], 2 * np.pi / band[0]
    fra = rail_track.irregular("fra", "6", length=5000.0, ds=0.25, wavelengths=band, seed=3)
    want = quad(lambda w: 1e-4 * 0.25 * 0.0339 * 0.8245 ** 2 / (w ** 2 * (w ** 2 + 0.8245 ** 2)), w_lo, w_hi,
                limit=200)[0]
    assert np.var(fra.columns["z"]) == pytest.approx(want, rel=0.03)
    ger = rail_track.irregular("german", "high", length=5000.0, ds=0.25, wavelengths=band, seed=4)
    want = quad(lambda w: 6.125e-7 * 0.8246 ** 2 / ((w ** 2 + 0.0206 ** 2) * (w ** 2 + 0.8246 ** 2)), w_lo, w_hi,
                limit=200)[0]
    assert np.var(ger.columns["y"]) == pytest.approx(want, rel=0.03)


def test_curve_transition_and_kink_geometry(tmp_path):
    cv = rail_track.curve_transition(radius=200.0, cant=0.1, transition=40.0, lead=100.0, curve=50.0)
    k, c = cv.sample("curvature", np.array([50.0, 120.0, 160.0]))[0], cv.sample("cant", np.array([120.0]))[0]
    assert k == pytest.approx([0.0, -0.5 / 200.0, -1 / 200.0])
    assert c[0] == pytest.approx(-0.05)
    kink = rail_track.lateral_kink(radius=600.0, cant=0.128, amplitude=0.0117, span=6.0, at=200.0)
    y, slope = kink.sample("y", np.array([201.0, 203.0, 205.0]))
    assert abs(y[1]) == pytest.approx(0.0117)
    assert abs(slope[0]) == pytest.approx(0.0039, rel=1e-6)  # GM/TT0088 gradient
    out = tmp_path / "kink.csv"
    r = cosim_cli("track", "kink", "-o", out)
    assert r.returncode == 0, r.stderr
    assert "curvature [1/m]" in out.read_text()


BAD_TRACKS = {
    "decreasing": ("distance [m],y [m],z [m]\n0,0,0\n5,0,0\n4,0,0\n", "row 5, column 'distance [m]'"),
    "missing value": ("distance [m],y [m],z [m]\n0,0,0\n5,0\n", "row 4: expected 3 values"),
    "nan": ("distance [m],y [m],z [m]\n0,0,0\n5,nan,0\n", "row 4, column 'y [m]'"),
    "unit": ("distance [m],y [furlong],z [m]\n0,0,0\n5,0,0\n", "column 2 ('y'): unknown unit"),
    "text": ("distance [m],y [m],z [m]\n0,0,0\n5,abc,0\n", "row 4, column 'y [m]': expected a number"),
    "no column": ("distance [m],z [m]\n0,0\n500,0\n", "has no column 'y'"),
}


@pytest.mark.parametrize("case", list(BAD_TRACKS))
def test_bad_rail_track_files_get_one_line(built_fmus, tmp_path, case):
    text, expected = BAD_TRACKS[case]
    (tmp_path / "t.csv").write_text("# cosim track v1\n" + text)
    orch = vehicles.restrained_wheelset(speed=10.0)
    orch["track"]["file"] = "t.csv"
    orch["stop_time"] = 0.1
    r = cosim_cli("run", _write(tmp_path, orch), "-o", tmp_path / "x.mcap")
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr
    assert "t.csv" in lines[0] and expected in lines[0], lines[0]


def test_shipped_rail_orchestrations_load():
    from cosim import orchestration

    for name in ("restrained_wheelset.json", "car_002_S1.json"):
        orch = orchestration.load(ORCH / name)
        assert orch.description


def test_four_axle_flagship_batch_reduced_local_and_dask_agree(built_fmus, tmp_path):
    """batch_four_axle.json cut to two layouts, one conicity and speed and 60 m of track."""
    from distributed import Client, LocalCluster

    from cosim.studies import batch as batch_mod

    spec = json.loads((ORCH / "batch_four_axle.json").read_text())
    spec["orchestration"] = str(ORCH / spec["orchestration"])
    spec["cases"] = [c for c in spec["cases"] if c["name"] in ("S1", "S2")]
    spec["grid"] = {"rail[1-4].lambda": [0.5], "track.speed": [33.5]}
    spec["set"]["track.run_length"] = 60.0
    for m in spec["metrics"]:
        m["window"] = [0.5, None]
    path = tmp_path / "b.json"
    path.write_text(json.dumps(spec))
    b = batch_mod.load(path)
    local = batch_mod.run(b, tmp_path / "local", workers=2, progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        dask = batch_mod.run(b, tmp_path / "dask", scheduler=client, progress=False)
    assert [r["status"] for r in local.rows] == ["ok", "ok"] == [r["status"] for r in dask.rows]
    for a, d in zip(local.rows, dask.rows):
        assert a["metrics"] == d["metrics"]  # bit for bit
    pys = {x["case"]: x["primary_yaw_stiffness"] for x in pq.read_table(tmp_path / "local" / "summary.parquet").to_pylist()}
    assert pys == pytest.approx({"S1": 15.00e6, "S2": 7.99e6}, rel=1e-9)  # 003 Table 2, PYS (abs)
    s1, s2 = (r["metrics"] for r in local.rows)
    assert s1["rms_floor1_lateral"] > 0.0 and s2["rms_floor1_lateral"] != s1["rms_floor1_lateral"]
    log = read(tmp_path / "local" / "runs" / local.rows[1]["run"] / "run.mcap",
               signals=["body.floor1.y.a", "body.floor2.y.a"])
    a1, a2 = (log[f"body.floor{i}.y.a"][log.time >= 0.5] for i in (1, 2))
    assert s2["rms_floor1_lateral"] == pytest.approx(float(np.sqrt(np.mean(a1 ** 2))), rel=1e-9)
    both = (np.sqrt(np.mean(a1 ** 2)) + np.sqrt(np.mean(a2 ** 2))) / 2  # 003: the mean over both bogies
    assert s2["rms_floor_lateral"] == pytest.approx(float(both), rel=1e-9)


def test_contact_flange_gravitational_stiffness_and_saturation_at_start(built_fmus, tmp_path):
    """Forces of the contact FMU at t = 0 against the formulas by hand: a wheelset displaced beyond
    its flange clearance, at rest in yaw (no creep from motion), then with saturated creep."""
    orch = vehicles.restrained_wheelset(speed=20.0, kx=0.0, ky=0.0)
    c = orch["instances"]["contact"]["parameters"]
    c.update(flange=True, flange_gap=0.008, k_flange=1.5e7, gravitational_stiffness=True)
    orch["stop_time"], orch["step_size"] = 0.002, 1e-3
    res = simulate(_write(tmp_path, orch), output=tmp_path / "f.mcap", sets=["wheelset.y0=0.01"])
    log = read(res.log_path)
    W, lam, a = c["W"], c["lambda"], c["a"]
    assert log["contact.sumY"][0] == pytest.approx(-1.5e7 * (0.01 - 0.008) - W * lam / a * 0.01, rel=1e-9)
    assert log["contact.Y_r"][0] == pytest.approx(-W * lam / a * 0.01 / 2, rel=1e-9)
    # yaw rate 0.01 rad/s at 20 m/s: longitudinal creepage a·ψ'/V (plus λ·y/r0) saturates at μ = 0.1
    c.update(flange=False, saturation="johnson-vermeulen", mu=0.1)
    res = simulate(_write(tmp_path, orch, "s.json"), output=tmp_path / "s.mcap",
                   sets=["wheelset.y0=0.01", "wheelset.yaw_v0=0.01"])
    log = read(res.log_path)
    xi = -(a * 0.01 / 20.0 + lam * 0.01 / c["r0"])
    t_lin = c["f33"] * abs(xi)
    beta = t_lin / (0.1 * W / 2)
    sat = 0.1 * W / 2 * (beta - beta ** 2 / 3 + beta ** 3 / 27) if beta < 3 else 0.1 * W / 2
    assert log["contact.xi_x_l"][0] == pytest.approx(xi, rel=1e-9)
    assert abs(log["contact.Tx_l"][0]) == pytest.approx(sat, rel=1e-9)


def test_four_axle_study_files_match_their_generators_and_table_2(built_fmus):
    """The shipped 003 batch and optimisation files are what cosim.vehicles writes, and the
    optimisation's objective gives the paper's PYS: 15.00 MN·m/rad for the default, 7.99 for S2."""
    from cosim.studies import optimize

    assert json.loads((ORCH / "batch_four_axle.json").read_text()) == json.loads(json.dumps(vehicles.four_axle_batch()))
    assert json.loads((ORCH / "optimize_four_axle_S2.json").read_text()) == \
        json.loads(json.dumps(vehicles.four_axle_optimize("S2")))
    study = optimize.load(ORCH / "optimize_four_axle_S2.json")
    assert len(study.conditions) == 9
    strict = sorted(name for name, _, bounds in study.conditions if bounds)
    assert strict == ["conicity 0.3 at 33.5 m/s", "conicity 0.5 at 33.5 m/s"]  # 003 Section 3.1: 100 %
    ev = optimize.Evaluator(study, runner=None, out=None, progress=False)
    assert ev.objective({}, {}, default=True) == pytest.approx(15.00e6, rel=1e-9)
    s2 = next(c["set"] for c in json.loads((ORCH / "batch_four_axle.json").read_text())["cases"] if c["name"] == "S2")
    assert ev.objective({k: s2[k] for k in study.bounds}, {}) == pytest.approx(7.99e6, rel=1e-9)


def test_a_range_whose_upper_trials_all_fail_numerically_is_undetermined_not_stable(monkeypatch, built_fmus):
    """Trials decaying up to 100 m/s and failing numerically above: V_cr is not 'above the range'."""
    def fake(job):
        v = job[1]
        return {"speed": v, "sigma": -1.0, "frequency": 2.0, "amplitude": 1e-3,
                "numerical": "the energy monitor flagged it" if v > 100.0 else None}

    monkeypatch.setattr(critical_speed, "_trial", fake)
    res = critical_speed.search(ORCH / "restrained_wheelset.json", 40.0, 160.0, points=4, workers=1)
    assert res.status == "undetermined" and res.v_cr is None
    assert "V_cr is above 80.000 m/s, not determined" in critical_speed.format_result(res)
    monkeypatch.setattr(critical_speed, "_trial", lambda job: dict(fake(job), numerical=None))
    assert critical_speed.search(ORCH / "restrained_wheelset.json", 40.0, 160.0, points=4, workers=1).status == "stable"
