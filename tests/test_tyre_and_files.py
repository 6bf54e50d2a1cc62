"""Tyre lift-off against a monolithic reference; instances from .fmu files."""
import json
import shutil

import numpy as np

from conftest import ORCH
from cosim.logs import read
from cosim.run import simulate

import reference


def test_tyre_lift_off_on_a_road_drop(tmp_path, built_fmus):
    """A 0.1 m drop: the wheel leaves the road (load clipped at zero) and lands again."""
    raw = json.loads((ORCH / "quarter_car_passive.json").read_text())
    (tmp_path / "drop.csv").write_text("distance [m],z [m]\n0,-0.1\n500,-0.1\n")
    raw["track"]["file"] = str(tmp_path / "drop.csv")
    raw["instances"]["tyre"]["parameters"].update(liftoff=True, F_static=(317.5 + 45.4) * 9.81)
    p = tmp_path / "drop.json"
    p.write_text(json.dumps(raw))
    log = read(simulate(p, output=tmp_path / "drop.mcap", step_size=2e-4).log_path)
    assert log["tyre.contact"].min() == 0.0 and log["tyre.contact"][-1] == 1.0
    assert log["tyre.load"].min() == -(317.5 + 45.4) * 9.81  # total load never below zero
    acc_ref, d_ref = reference.liftoff(317.5, 45.4, 22000.0, 1500.0, 192000.0, (317.5 + 45.4) * 9.81, -0.1, log.time)
    rms = lambda x: np.sqrt(np.mean(x ** 2))  # noqa: E731
    assert abs(rms(log["body.top.z.a"]) - rms(acc_ref)) / rms(acc_ref) < 0.01
    assert abs(np.abs(log["strut.deflection"]).max() - np.abs(d_ref).max()) / np.abs(d_ref).max() < 0.01


def test_instance_from_an_fmu_file(tmp_path, built_fmus):
    shutil.copy(built_fmus["strut"], tmp_path / "my_strut.fmu")
    raw = json.loads((ORCH / "quarter_car_parallel_inerter.json").read_text())
    raw["instances"]["strut"]["fmu"] = "my_strut.fmu"  # relative to the orchestration file
    raw["track"]["file"] = str(ORCH / "tracks" / "step_0p1m.csv")
    p = tmp_path / "file.json"
    p.write_text(json.dumps(raw))
    a = read(simulate(p, output=tmp_path / "a.mcap").log_path)["body.top.z.a"]
    b = read(simulate(ORCH / "quarter_car_parallel_inerter.json", output=tmp_path / "b.mcap").log_path)["body.top.z.a"]
    assert np.array_equal(a, b)
