"""Orchestration loading: port expansion, sum connections, overrides, graph and loop report."""
import json

import numpy as np

from conftest import ORCH
from cosim import orchestration
from cosim.logs import read
from cosim.run import simulate


def test_port_connection_expands_both_directions(built_fmus):
    o = orchestration.load(ORCH / "quarter_car_passive.json")
    pairs = {(c.sources[0], c.target) for c in o.connections}
    assert ("body.bottom.z.x", "strut.top.z.x") in pairs and ("body.bottom.z.a", "strut.top.z.a") in pairs
    assert ("strut.top.z.F", "body.bottom.z.F") in pairs
    assert ("wheel.bottom.z.v", "tyre.top.z.v") in pairs and ("tyre.top.z.F", "wheel.bottom.z.F") in pairs
    assert not any(c.target == "tyre.top.z.a" for c in o.connections)  # the tyre has no .a input
    assert {t.target for t in o.track_inputs} == {"tyre.road.z.x", "tyre.road.z.v"}


def test_overrides(built_fmus):
    o = orchestration.load(ORCH / "quarter_car_passive.json", sets=["strut.k=30000", "strut.network=S2"],
                           stop_time=1.0, step_size=5e-4, algorithm="jacobi", extrapolation=0)
    assert o.parameters("strut")["k"] == 30000 and o.parameters("strut")["network"] == "S2"
    assert (o.stop_time, o.step_size, o.algorithm, o.extrapolation) == (1.0, 5e-4, "jacobi", 0)


def test_sum_connection_adds_outputs(tmp_path, built_fmus):
    """Two struts on one body port summed into its force input act as one strut of k1 + k2."""
    raw = json.loads((ORCH / "quarter_car_passive.json").read_text())
    raw["track"]["file"] = str(ORCH / "tracks" / "step_0p1m.csv")
    raw["instances"]["strut"]["parameters"]["k"] = 12000.0
    raw["instances"]["strut2"] = {"fmu": "strut", "parameters": {"network": "k", "k": 10000.0}}
    conns = [{"from": "wheel.bottom.z", "to": "tyre.top.z"}]
    for strut in ("strut", "strut2"):
        conns += [{"from": f"body.bottom.z.{q}", "to": f"{strut}.top.z.{q}"} for q in "xva"]
        conns += [{"from": f"wheel.top.z.{q}", "to": f"{strut}.bottom.z.{q}"} for q in "xva"]
    # forces sum into the bodies, and so (for impedance coupling, the default) do their K, C, B
    for q in "FKCB":
        conns += [{"from": [f"strut.top.z.{q}", f"strut2.top.z.{q}"], "to": f"body.bottom.z.{q}"},
                  {"from": [f"strut.bottom.z.{q}", f"strut2.bottom.z.{q}"], "to": f"wheel.top.z.{q}"}]
    raw["connections"] = conns
    p = tmp_path / "two.json"
    p.write_text(json.dumps(raw))
    two = read(simulate(p, output=tmp_path / "two.mcap").log_path)
    one = read(simulate(ORCH / "quarter_car_passive.json", output=tmp_path / "one.mcap").log_path)
    assert np.allclose(two["body.top.z.a"], one["body.top.z.a"], rtol=1e-9, atol=1e-9)


def test_loop_is_detected_and_reported(tmp_path, built_fmus):
    res = simulate(ORCH / "quarter_car_parallel_inerter.json", output=tmp_path / "a.mcap")
    assert set(res.stats.torn) == {"strut.top.z.a", "strut.bottom.z.a"}
    assert any("body.bottom.z.a" in loop and "strut.top.z.F" in loop for loop in res.stats.loops)
    log = read(res.log_path)
    assert "master.loop_residual" in log and log["master.loop_residual"][0] == 0.0
