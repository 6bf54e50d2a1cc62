"""The test rig and strut identification."""
import json

import numpy as np
import pytest

from conftest import ORCH, cosim_cli
from cosim.logs import read

TRUE = {"k": 30940.0, "c": 2000.0, "b": 115.31}  # the 000 paper's ball-screw strut
SHORT = ["--set", "rig.duration=12", "--stop-time", "13", "--step-size", "1e-3"]


def identify(tmp_path, *extra_run):
    out = tmp_path / "rig.mcap"
    r = cosim_cli("run", ORCH / "rig_ballscrew_strut.json", "-o", out, "-q", *SHORT, *extra_run)
    assert r.returncode == 0, r.stderr
    png = tmp_path / "bode.png"
    r = cosim_cli("identify", out, "--json", "--plot", png)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout), png, out


def test_identify_recovers_the_ballscrew_strut(tmp_path, built_fmus):
    res, png, _ = identify(tmp_path)
    for name, value in TRUE.items():
        assert res["fit"][name] == pytest.approx(value, rel=0.01), name
    import matplotlib.image

    img = matplotlib.image.imread(png)
    assert img.shape[0] > 300 and img.shape[1] > 300


def test_identify_with_one_percent_load_cell_noise(tmp_path, built_fmus):
    res0, _, out = identify(tmp_path)
    rms = np.sqrt(np.mean(read(out)["rig.load_cell"] ** 2))
    res, _, _ = identify(tmp_path, "--set", f"rig.noise={0.01 * rms}", "--set", "rig.seed=3")
    for name, value in TRUE.items():
        assert res["fit"][name] == pytest.approx(value, rel=0.03), name


def test_servo_follows_its_second_order_law(tmp_path, built_fmus):
    """At 20 Hz a 50 Hz servo with ζ = 0.7 gives X/X_cmd = ωn² / (ωn² − ω² + 2jζωnω)."""
    raw = json.loads((ORCH / "rig_mechatronic_2hz.json").read_text())
    raw["instances"]["rig"]["parameters"].update(frequency=20.0, bandwidth=50.0, damping=0.7)
    p = tmp_path / "servo.json"
    p.write_text(json.dumps(raw))
    out = tmp_path / "servo.mcap"
    r = cosim_cli("run", p, "-o", out, "-q", "--stop-time", "1.0")
    assert r.returncode == 0, r.stderr
    log = read(out)
    keep = log.time > 0.5
    t, w = log.time[keep], 2 * np.pi * 20.0
    basis = np.column_stack([np.sin(w * t), np.cos(w * t)])
    cx = np.linalg.lstsq(basis, log["rig.x"][keep], rcond=None)[0]
    cc = np.linalg.lstsq(basis, log["rig.x_cmd"][keep], rcond=None)[0]
    measured = (cx[0] + 1j * cx[1]) / (cc[0] + 1j * cc[1])
    wn = 2 * np.pi * 50.0
    expected = wn ** 2 / (wn ** 2 - w ** 2 + 2j * 0.7 * wn * w)
    assert abs(measured / expected - 1) < 1e-3


def test_force_and_stroke_limits(tmp_path, built_fmus):
    """A saturated 5 kg actuator driving a 7 kg inerter is a strongly coupled loop: implicit master."""
    out = tmp_path / "lim.mcap"
    r = cosim_cli("run", ORCH / "rig_mechatronic_10hz.json", "-o", out, "-q", "--stop-time", "0.5",
                  "--set", "rig.force_limit=1500", "--set", "rig.stroke=0.003", "--algorithm", "implicit")
    assert r.returncode == 0, r.stderr
    log = read(out)
    assert np.abs(log["rig.actuator_force"]).max() <= 1500 + 1e-6
    assert np.abs(log["rig.x_cmd"]).max() <= 0.003 + 1e-12
    assert np.abs(log["rig.actuator_force"]).max() >= 0.999 * 1500  # it did saturate
    assert np.all(np.isfinite(log["strut.force"]))


def test_mechatronic_rig_matches_the_admittance(tmp_path, built_fmus):
    out = tmp_path / "m.mcap"
    r = cosim_cli("run", ORCH / "rig_mechatronic_2hz.json", "-o", out, "-q")
    assert r.returncode == 0, r.stderr
    r = cosim_cli("identify", out, "--json", "--fit", "none", "--plot", tmp_path / "m.png")
    th = json.loads(r.stdout)["theory"]
    assert th["max_magnitude_error_pct"] < 1.0 and th["max_phase_error_deg"] < 1.0


def _rig(tmp_path, params, stop=1.0):
    raw = json.loads((ORCH / "rig_mechatronic_2hz.json").read_text())
    raw["instances"]["rig"]["parameters"] = params
    p = tmp_path / "profile.json"
    p.write_text(json.dumps(raw))
    out = tmp_path / "profile.mcap"
    r = cosim_cli("run", p, "-o", out, "-q", "--stop-time", str(stop), "--step-size", "1e-3")
    assert r.returncode == 0, r.stderr
    return read(out)


def test_profiles_file_step_multisine(tmp_path, built_fmus):
    csv = tmp_path / "x.csv"
    csv.write_text("time [s],x [m]\n0,0\n0.5,0.004\n1.0,-0.002\n")
    log = _rig(tmp_path, {"profile": "file", "file": str(csv)})
    assert np.allclose(log["rig.x_cmd"], np.interp(log.time, [0, 0.5, 1.0], [0, 0.004, -0.002]), atol=1e-12)
    log = _rig(tmp_path, {"profile": "step", "amplitude": 0.003, "t_step": 0.2})
    assert np.all(log["rig.x_cmd"][log.time < 0.2 - 1e-9] == 0) and log["rig.x"][-1] == pytest.approx(0.003, rel=1e-3)
    log = _rig(tmp_path, {"profile": "multisine", "amplitude": 0.001, "frequencies": "3 7 11", "seed": 4},
               stop=4.0)
    spec = np.abs(np.fft.rfft(log["rig.x_cmd"][:-1]))
    f = np.fft.rfftfreq(len(log.time) - 1, 1e-3)
    peaks = sorted(f[np.argsort(spec)[-3:]])
    assert np.allclose(peaks, [3, 7, 11])


def test_identify_compares_with_a_given_admittance(tmp_path, built_fmus):
    _, _, out = identify(tmp_path)
    r = cosim_cli("identify", out, "--json", "--fit", "none", "--plot", tmp_path / "g.png",
                  "--admittance", "k || c || b; k=30940, c=2000, b=115.31")
    th = json.loads(r.stdout)["theory"]
    assert th["max_magnitude_error_pct"] < 2.0  # the shortened, 1 ms chirp of these tests
    r = cosim_cli("identify", out, "--json", "--fit", "none", "--plot", tmp_path / "g.png",
                  "--admittance", "k || c; k=30940, c=2000")
    assert json.loads(r.stdout)["theory"]["max_magnitude_error_pct"] > 50  # the inerter is missing
    r = cosim_cli("identify", out, "--admittance", "k || m; k=1")
    assert r.returncode == 2 and "--admittance" in r.stderr and "Traceback" not in r.stderr


def test_identify_knows_the_mechatronic_layouts(tmp_path, built_fmus):
    out = tmp_path / "ms4.mcap"
    r = cosim_cli("run", ORCH / "rig_mechatronic_10hz.json", "-o", out, "-q", "--set", "strut.layout=MS4",
                  "--set", "strut.b=60", "--set", "strut.c=3000", "--set", "strut.k=2e4")
    assert r.returncode == 0, r.stderr
    r = cosim_cli("identify", out, "--json", "--fit", "none", "--plot", tmp_path / "ms4.png")
    th = json.loads(r.stdout)["theory"]
    assert th["max_magnitude_error_pct"] < 1.0 and th["max_phase_error_deg"] < 1.0
