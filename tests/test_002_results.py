"""The 002 paper's inerter designs: V_cr of each printed design against the eigenvalues of the
monolithic model of the same equations (tests/reference.py), and the comfort index J1 from a
co-simulated step against the H2 norm of that model and the paper's printed values."""
import json

import numpy as np
import pytest

import reference as ref
from conftest import cosim_cli
from cosim.errors import CosimError
from cosim.logs import read
from cosim.review import metrics
from cosim.run import simulate
from cosim.studies import critical_speed
from cosim.vehicles import designs_002 as designs
from cosim.vehicles import rail


def _write(tmp_path, orch, name):
    p = tmp_path / name
    p.write_text(json.dumps(orch))
    return p


def test_layout_names_locations_and_design_files(tmp_path):
    d = designs.parse_layout("S2@Q_sx")
    assert d.units == {"sx": designs.Unit("S2", c=1e5, b=5000.0)} and d.v_cr_kmh == 385.0
    both = designs.parse_layout("S2@Q_pz+MS1@Q_sy")
    assert set(both.units) == {"pz", "sy"} and both.units["sy"].mechatronic
    with pytest.raises(CosimError, match=r"prints no values for S3 at Q_px .*--design file"):
        designs.parse_layout("S3@Q_px")
    with pytest.raises(CosimError, match=r"unknown location 'Q_qq'"):
        designs.parse_layout("S2@Q_qq")
    # the generated car: S2 at the secondary longitudinal location only, Table 2 defaults elsewhere
    orch = rail.train_002(1, "S2@Q_sx")
    s1l, p1l = orch["instances"]["s1l"]["parameters"], orch["instances"]["p1l"]["parameters"]
    assert (s1l["network_x"], s1l["c_x"], s1l["b_x"]) == ("S2", 1e5, 5000.0)
    assert (s1l["network_y"], s1l["c_y"]) == ("S1", 1.8e3) and (p1l["network_x"], p1l["c_x"]) == ("S1", 1e4)
    # a design file for a cell the paper leaves blank; a mistake is one line naming file, key and what is expected
    good = tmp_path / "s3.json"
    good.write_text(json.dumps({"Q_px": {"layout": "S3", "c": 1e4, "b": 200}}))
    out = tmp_path / "s3_car.json"
    r = cosim_cli("vehicle", "train", "--design", good, "-o", out)
    assert r.returncode == 0, r.stderr
    assert json.loads(out.read_text())["instances"]["p1l"]["parameters"]["network_x"] == "S3"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"Q_px": {"layout": "MS1", "c_m": 10, "b_m": 1}}))
    r = cosim_cli("vehicle", "train", "--design", bad, "-o", tmp_path / "x.json")
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert f"{bad}: Q_px.z_e: expected the circuit" in r.stderr
    assert not (tmp_path / "x.json").exists()


# the printed designs: 002 Table 3's cells (S2 at four locations, MS1 at Q_sy with eq. 3's Z_e),
# Table 4's optimised S1 and Table 5's S2 and MS1 (Table 4's S2 and MS1: test_impedance.py)
DESIGNS = ["S2@Q_py", "S2@Q_pz", "S2@Q_sx", "S2@Q_sz", "MS1@Q_sy", "S1-T4", "S2-T5", "MS1-T5"]


@pytest.mark.parametrize("layout", DESIGNS)
def test_002_design_critical_speed_matches_the_eigenvalues(layout, tmp_path, built_fmus):
    """Time-domain V_cr (3 s trials, 2 ms, auto) within 1 % of the monolithic model's eigenvalues;
    the search's bracket is ±10 % about them, so it must find the crossing, not be given it.  No
    trial below V_cr may be a numerical failure (MS1-T5's trial at 1.1·V_cr, hunting, is flagged
    by the energy monitor at t = 0.1 s: 2.01 % against the 2 % threshold, 0.9 % by its end)."""
    orch = rail.train_002(1, layout, stop_time=3.0)
    veh = ref.rail_vehicle_from_orchestration(orch)
    v_eig = ref.eigen_critical_speed(veh.state_matrix, 20.0, 600.0)
    res = critical_speed.search(_write(tmp_path, orch, "car.json"), 0.9 * v_eig, 1.1 * v_eig, points=3, workers=2)
    assert res.status == "found"
    assert res.v_cr == pytest.approx(v_eig, rel=0.01)
    assert all(tr.speed > 1.05 * res.v_cr for tr in res.trials if tr.numerical)


def test_002_two_car_train_of_table5_s2_critical_speed_matches_the_eigenvalues(tmp_path, built_fmus):
    """Two Table 5 S2 cars joined by the couplers (47 FMUs): V_cr within 2 % of the monolithic
    model's eigenvalues (every car's leading wheelset disturbed, as cosim critical-speed does).
    6 s trials: the two cars' hunting modes lie close in frequency, and 3 s of response does not
    separate them (275.7 m/s, −2.2 %)."""
    orch = rail.train_002(2, "S2-T5", stop_time=6.0)
    v_eig = ref.eigen_critical_speed(ref.rail_vehicle_from_orchestration(orch).state_matrix, 20.0, 600.0)
    res = critical_speed.search(_write(tmp_path, orch, "train.json"), 0.9 * v_eig, 1.1 * v_eig, points=3, workers=2)
    assert res.status == "found"
    assert res.v_cr == pytest.approx(v_eig, rel=0.02)


@pytest.mark.parametrize("layout,paper", [("S1", 12.4934), ("S2-T5", 7.1107)])
def test_j1_from_a_cosimulated_step_matches_the_h2_norm_and_the_paper(layout, paper, tmp_path, built_fmus):
    """002's J1 = ‖T‖₂ from one wheel's vertical profile to the car body's vertical velocity: from
    the body acceleration after a 1 mm step under the leading left wheel (cosim, 2 ms) within 2 % of
    the monolithic model's H2 norm (Lyapunov), which itself reproduces the paper's printed J1
    (Table 2 defaults: 12.4934; Table 5's S2: 7.1107)."""
    orch = rail.train_002(1, layout, speed=30.0, stop_time=8.0, vertical_step=1e-3)
    orch["log"] = {"signals": ["body.cog.z.*"], "decimation": 1}
    res = simulate(_write(tmp_path, orch, "j1.json"), output=tmp_path / "j1.mcap")
    log = read(res.log_path)
    got = metrics.h2_norm_from_step(log.time, log["body.cog.z.a"], 1e-3)
    want = ref.rail_vehicle_from_orchestration(orch).h2_norm(30.0, ("body", "z"), ("ws1", 1.0))
    assert got == pytest.approx(want, rel=0.02)
    assert want == pytest.approx(paper, rel=1e-4)


def test_h2_norm_from_step_on_an_oscillator():
    """x'' + 2ζω x' + ω² x = ω² u: the H2 norm from u to x' is √(ω³/(4ζ)); y = x'' after a unit
    step (analytic).  A record that ends before the response decays is refused."""
    w, z = 2 * np.pi * 1.5, 0.1
    wd = w * np.sqrt(1 - z * z)
    t = np.arange(0.0, 12.0, 1e-3)
    xdd = w * w / wd * np.exp(-z * w * t) * (wd * np.cos(wd * t) - z * w * np.sin(wd * t))
    assert metrics.h2_norm_from_step(t, 0.01 * xdd, 0.01) == pytest.approx(np.sqrt(w ** 3 / (4 * z)), rel=2e-3)
    with pytest.raises(ValueError, match="not decayed"):
        metrics.h2_norm_from_step(t[:1500], xdd[:1500], 1.0)
