"""Implicit coupling: the one-wheel train's high-inertance designs and the 001 quarter-car sweep."""
import json

import numpy as np
import pytest

from conftest import ORCH, cosim_cli
from cosim.logs import read
from cosim.run import simulate

import reference


def rms(x):
    return float(np.sqrt(np.mean(np.asarray(x) ** 2)))


def strut_params(name, inst):
    p = json.loads((ORCH / f"one_wheel_train_{name}.json").read_text())["instances"][inst]["parameters"]
    return {"network": p["network"], "k": p["k"], "c": p["c"], "b": p.get("b", 0.0)}


def test_explicit_jacobi_diverges_on_A2_and_the_energy_monitor_names_it_first(tmp_path, built_fmus):
    """Plain Jacobi (no impedance coupling) on b/m_bogie = 26 at the 000 paper's step: the coupling
    energy monitor names the inerter strut q1 in a warning line while the values are still finite,
    then the run stops on the run-away."""
    out = tmp_path / "j.mcap"
    r = cosim_cli("run", ORCH / "one_wheel_train_A2.json", "--algorithm", "jacobi", "--step-size", "1e-4",
                  "-o", out)
    assert r.returncode == 3, r.stderr
    lines = r.stderr.strip().splitlines()
    line = lines[-1]
    assert "became" in line and ("first non-finite" in line or "first diverging" in line)
    warned = [x for x in lines[:-1] if x.startswith("cosim: warning: the coupling of q1 ")]
    assert warned and len(warned) == len(lines) - 1
    t_warn = float(warned[0].split("by t = ")[1].split(" s")[0])
    t_stop = float(line.split("at t = ")[1].split(" s")[0])
    assert t_warn < t_stop
    log = read(out)
    assert not log.complete and log.status.reason.startswith("stopped: ") and log.time[-1] < 0.5  # readable
    assert np.all(np.isfinite(log["body.top.z.x"][log.time <= t_warn]))
    assert "% of the energy that crossed it" in warned[0]


@pytest.mark.parametrize("name", ["A2", "B3"])
def test_implicit_runs_high_inertance_designs_like_the_monolithic_model(name, tmp_path, built_fmus):
    res = simulate(ORCH / f"one_wheel_train_{name}.json", output=tmp_path / f"{name}.mcap", stop_time=2.0,
                   algorithm="implicit", step_size=1e-4)
    log = read(res.log_path)
    z_ref, _ = reference.one_wheel_train(strut_params(name, "q1"), strut_params(name, "q2"), log.time)
    z = log["body.top.z.x"]
    assert abs(rms(z) - rms(z_ref)) / rms(z_ref) < 0.005
    assert abs(np.abs(z).max() - np.abs(z_ref).max()) / np.abs(z_ref).max() < 0.01
    assert log["master.iterations"][1:].max() >= 1


def test_force_step_source_is_selectable(tmp_path, built_fmus):
    res = simulate(ORCH / "one_wheel_train_B3.json", output=tmp_path / "f.mcap", stop_time=1.0,
                   sources=["rail_step=0", "force_step=1"], algorithm="implicit")
    log = read(res.log_path)
    z_ref, _ = reference.one_wheel_train(strut_params("B3", "q1"), strut_params("B3", "q2"), log.time,
                                         z_rail=0.0, f_body=1.0)
    z = log["body.top.z.x"]
    assert abs(rms(z) - rms(z_ref)) / rms(z_ref) < 0.005
    assert np.all(log["body.F_ext"] == 1.0)


def test_quarter_car_inertance_sweep_under_the_implicit_master(tmp_path, built_fmus):
    """001 sweep b = 0…320 kg: every point within 0.5 % of the monolithic model, and the optimum
    and the RMS at b = 0 and at the optimum as in the paper's Table 2 (passive, step)."""
    bs = [0, 2, 4, 5, 6, 7, 8, 10, 20, 40, 80, 160, 320]
    got = {}
    for b in bs:
        res = simulate(ORCH / "quarter_car_parallel_inerter.json", output=tmp_path / "s.mcap",
                       algorithm="implicit", sets=[f"strut.b={b}"])
        log = read(res.log_path)
        a_ref, _ = reference.parallel(317.5, 45.4, 22000.0, 1500.0, b, 192000.0, 0.1, log.time)
        got[b] = rms(log["body.top.z.a"])
        assert abs(got[b] - rms(a_ref)) / rms(a_ref) < 0.005, (b, got[b], rms(a_ref))
    b_opt = min(got, key=got.get)
    assert b_opt == 6  # the paper's optimum
    assert got[0] == pytest.approx(2.0046, rel=0.01)
    assert got[b_opt] == pytest.approx(1.9640, rel=0.01)


def _qc(tmp_path, algorithm, b=320.0, name="qc.json"):
    raw = json.loads((ORCH / "quarter_car_parallel_inerter.json").read_text())
    raw["track"]["file"] = str(ORCH / "tracks" / "step_0p1m.csv")
    raw["instances"]["strut"]["parameters"]["b"] = b
    raw["algorithm"] = algorithm
    p = tmp_path / name
    p.write_text(json.dumps(raw))
    return p


def test_step_that_does_not_converge_is_split_or_reported(tmp_path, built_fmus):
    """b = 320 kg with at most 5 iterations: the first 1 ms steps need more, halves converge."""
    p = _qc(tmp_path, {"name": "implicit", "max_iterations": 5})
    r = cosim_cli("run", p, "-o", tmp_path / "a.mcap")
    assert r.returncode == 3 and "did not converge in 5 iterations" in r.stderr
    assert "min_step_size" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    p = _qc(tmp_path, {"name": "implicit", "max_iterations": 5, "min_step_size": 1.25e-4}, name="split.json")
    log = read(simulate(p, output=tmp_path / "b.mcap").log_path)
    a_ref, _ = reference.parallel(317.5, 45.4, 22000.0, 1500.0, 320.0, 192000.0, 0.1, log.time)
    assert abs(rms(log["body.top.z.a"]) - rms(a_ref)) / rms(a_ref) < 0.005
    assert log["master.iterations"].max() > 5  # the split steps' iterations add up


def test_fmu_that_cannot_roll_back_is_named(tmp_path, built_fmus):
    import zipfile

    src = built_fmus["tyre"]
    dst = tmp_path / "stateless_tyre.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'canGetAndSetFMUstate="true"', b'canGetAndSetFMUstate="false"')
            zout.writestr(item, data)
    raw = json.loads(_qc(tmp_path, {"name": "implicit"}, b=6.0).read_text())
    raw["instances"]["tyre"]["fmu"] = str(dst)
    p = tmp_path / "norb.json"
    p.write_text(json.dumps(raw))
    r = cosim_cli("run", p, "-o", tmp_path / "c.mcap")
    assert r.returncode == 2 and "instances.tyre" in r.stderr and "cannot save its state" in r.stderr
    r = cosim_cli("run", p, "-o", tmp_path / "c.mcap", "--algorithm", "gauss-seidel")
    assert r.returncode == 0, r.stderr


def test_accelerators_agree_on_the_quarter_car(tmp_path, built_fmus):
    """Constant relaxation, Aitken and IQN-ILS converge to the same solution (b = 40 kg, 1 s)."""
    out = {}
    for acc in ({"name": "constant", "relaxation": 0.3}, {"name": "aitken", "relaxation": 0.3},
                {"name": "iqn-ils"}):
        p = _qc(tmp_path, {"name": "implicit", "max_iterations": 200, "acceleration": acc}, b=40.0,
                name=f"{acc['name']}.json")
        log = read(simulate(p, output=tmp_path / f"{acc['name']}.mcap", stop_time=1.0).log_path)
        out[acc["name"]] = (log["body.top.z.a"], log["master.iterations"][1:].mean())
    ref = out["iqn-ils"][0]
    for name, (a, its) in out.items():
        assert np.allclose(a, ref, rtol=0, atol=1e-4 * np.abs(ref).max()), name
    assert out["iqn-ils"][1] < out["constant"][1]
