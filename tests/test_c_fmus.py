"""FMUs from another tool: hand-written C FMUs (tests/c_fmu/elements.c, compiled here with gcc
against fmpy's FMI 2.0 headers) mixed with the project's pythonfmu mass, under every master.

System: a force-free 10 kg mass pushed by  U step → C gain K1 → C lag (T) → C gain K2 → body.top.z.F.
Analytic: F = A(1 − e^(−t/T)), A = K1·K2·U, so v = (A/m)(t − T(1 − e^(−t/T))) and
x = (A/m)(t²/2 − T·t + T²(1 − e^(−t/T))).  The second gain is switched on and signed only through
a Boolean and an Integer connection (its own start values are enable = false, sign = 0).
"""
import json

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from conftest import cosim_cli
from cosim.errors import CosimError
from cosim.logs import read
from cosim.run import simulate

U, K1, K2, T, M = 1.5, 2.0, 3.0, 0.05, 10.0
A = U * K1 * K2


def orchestration(tmp_path, files, algorithm, lag="lag", **alg):
    spec = {
        "description": "C gain -> C lag -> C gain -> python mass",
        "instances": {
            "g1": {"fmu": str(files["gain"]), "parameters": {"K": K1, "enable": True, "sign": 1}},
            "lag": {"fmu": str(files[lag]), "parameters": {"T": T, "label": "first-order lag"}},
            "g2": {"fmu": str(files["gain"]), "parameters": {"K": K2}},
            "body": {"fmu": "mass", "parameters": {"m": M}},
        },
        "connections": [
            {"from": "g1.y", "to": "lag.u"},
            {"from": "lag.x", "to": "g2.u"},
            {"from": "g1.enabled", "to": "g2.enable"},
            {"from": "lag.sign", "to": "g2.sign"},
            {"from": "g2.y", "to": "body.top.z.F"},
        ],
        "sources": {"u_step": {"to": "g1.u", "kind": "step", "value": U, "at": 0.0}},
        "start_time": 0.0, "stop_time": 1.0, "step_size": 1e-3,
        "algorithm": {"name": algorithm, "extrapolation": 2, **alg},
    }
    p = tmp_path / f"mixed_{algorithm}.json"
    p.write_text(json.dumps(spec))
    return p


def test_c_fmus_pass_fmpy_validate(c_fmu_files):
    for f in c_fmu_files.values():
        assert validate_fmu(str(f)) == [], f


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel", "implicit"])
def test_mixed_c_and_python_system_matches_the_analytic_response(algorithm, tmp_path, c_fmu_files, built_fmus):
    res = simulate(orchestration(tmp_path, c_fmu_files, algorithm), output=tmp_path / f"{algorithm}.mcap")
    log = read(res.log_path)
    t = log.time
    e = 1.0 - np.exp(-t / T)
    F = A * e
    v = A / M * (t - T * e)
    x = A / M * (t ** 2 / 2 - T * t + T ** 2 * e)
    # The lag is exact for its held (constant) input and the gains are exact, so the force at the
    # communication points is exact (1e-12).  The mass holds its force over a step at the value the
    # master gives at mid-step (quadratic extrapolation, or the trapezoid the implicit master
    # converges to): second order, by hand ≤ t·h²·max|F''|/(8m) = 1·1e-6·3600/80 ≈ 5e-5 m/s in v.
    # A first-order coupling (force held at its value at t_n) would be ≈ h·A/(2m) = 4.5e-4 m/s off.
    np.testing.assert_allclose(log["g2.y"], F, rtol=0, atol=1e-9 * A)
    np.testing.assert_allclose(log["body.top.z.v"], v, rtol=0, atol=1e-4)
    np.testing.assert_allclose(log["body.top.z.x"], x, rtol=0, atol=1e-4 * x[-1])
    # discrete signals crossed Boolean and Integer connections and are logged as float64
    assert np.all(log["g2.enable"] == 1.0) and np.all(log["g2.sign"] == 1.0)
    assert log["g2.enable"].dtype == np.float64
    n = np.rint((t - t[0]) / 1e-3)
    np.testing.assert_array_equal(log["lag.steps"], n)  # one doStep per communication step


def test_fixed_and_tunable_parameters_are_set_before_initialisation(tmp_path, c_fmu_files, built_fmus):
    """T and label are fixed (settable only before initialisation: the C FMU refuses them later) and
    K is tunable; all take the orchestration's values (T = 0.05 s: the lag reaches 63.2 % at t = T)."""
    res = simulate(orchestration(tmp_path, c_fmu_files, "gauss-seidel"), output=tmp_path / "p.mcap",
                   stop_time=0.1)
    log = read(res.log_path)
    k = int(np.argmin(np.abs(log.time - T)))
    assert log["lag.x"][k] == pytest.approx(K1 * U * (1 - np.exp(-1.0)), rel=1e-9)
    assert json.loads(log.metadata["cosim"]["parameters"])["lag"]["label"] == "first-order lag"


def test_implicit_master_names_the_instance_that_cannot_roll_back(tmp_path, c_fmu_files, built_fmus):
    p = orchestration(tmp_path, c_fmu_files, "implicit", lag="lag_norollback")
    r = cosim_cli("run", p, "-o", tmp_path / "x.mcap")
    assert r.returncode == 2
    line = r.stderr.strip()
    assert len(line.splitlines()) == 1 and "instances.lag" in line and "canGetAndSetFMUstate" in line
    assert not list(tmp_path.glob("x.mcap*")), "refused before the log is opened: no log, no partial file"
    # the explicit masters need no rollback and run it
    assert cosim_cli("run", p, "--algorithm", "jacobi", "-o", tmp_path / "j.mcap").returncode == 0


def test_implicit_master_does_not_split_the_step_of_a_fixed_step_fmu(tmp_path, c_fmu_files, built_fmus):
    # a tolerance no step meets forces splitting at the first step; the C lag cannot change its step
    p = orchestration(tmp_path, c_fmu_files, "implicit", tolerance=1e-12, max_iterations=2,
                      min_step_size=2.5e-4)
    out = tmp_path / "s.mcap"
    r = cosim_cli("run", p, "-o", out)
    assert r.returncode == 3
    line = r.stderr.strip()
    assert len(line.splitlines()) == 1 and "'lag'" in line and "canHandleVariableCommunicationStepSize" in line
    assert read(out).time[0] == 0.0  # the log holds the start point


def test_string_connection_is_refused_in_one_line(tmp_path, c_fmu_files, built_fmus):
    p = orchestration(tmp_path, c_fmu_files, "jacobi")
    spec = json.loads(p.read_text())
    spec["connections"].append({"from": "g2.steps", "to": "lag.label"})
    p.write_text(json.dumps(spec))
    with pytest.raises(CosimError, match=r"connections\[5\].to: 'lag.label' is not an input"):
        simulate(p, log=False)
