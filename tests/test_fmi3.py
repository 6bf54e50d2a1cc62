"""FMI 3.0 co-simulation FMUs beside FMI 2.0: hand-written C FMUs (tests/c_fmu/elements3.c, compiled
here against fmpy's FMI 3.0 headers, tests/c_fmus3.py) run by `cosim run` and compared with
`fmpy.simulate_fmu` on the same communication step, mixed with cosim's FMI 2.0 FMUs in a quarter
car under each algorithm, exported to SSP and back, and refused where cosim cannot run them."""
import json
import math
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from conftest import cosim_cli
from cosim.errors import CosimError
from cosim.logs import read
from cosim.run import simulate

H = 1e-3
ORCHESTRATIONS = Path(__file__).parent.parent / "orchestrations"


@pytest.fixture(scope="session")
def c3(tmp_path_factory):
    import c_fmus3

    d = tmp_path_factory.mktemp("c_fmus3")
    return {name: c_fmus3.build(name, d) for name in c_fmus3.MODEL}


def single(tmp_path, fmu, parameters, stop=1.0, algorithm="jacobi"):
    spec = {"description": "one FMI 3.0 FMU", "instances": {"m": {"fmu": str(fmu), "parameters": parameters}},
            "connections": [], "start_time": 0.0, "stop_time": stop, "step_size": H,
            "algorithm": {"name": algorithm}}
    p = tmp_path / "single.json"
    p.write_text(json.dumps(spec))
    return read(simulate(p, output=tmp_path / "single.mcap").log_path)


def reference(fmu, start_values, stop=1.0):
    """fmpy's own co-simulation of the FMU, one output per communication step."""
    return fmpy.simulate_fmu(str(fmu), start_time=0.0, stop_time=stop, step_size=H, output_interval=H,
                             start_values=start_values, fmi_type="CoSimulation")


def same(a, b):
    """Equal but for the round-off of the time grid (cosim's h = t[n+1] - t[n] and fmpy's step differ
    in the last bit, so exp(-h/T) may)."""
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def same_times(log, ref):
    n = min(len(log.time), len(ref["time"]))
    np.testing.assert_allclose(log.time[:n], ref["time"][:n], rtol=0, atol=1e-12)
    assert n >= int(round(1.0 / H))
    return n


def test_fmi3_test_fmus_pass_fmpy_validate(c3):
    for f in c3.values():
        assert validate_fmu(str(f)) == [], f


def test_continuous_fmu_matches_fmpy_and_the_exact_lag(tmp_path, c3):
    p = {"T": 0.1, "x0": 0.5, "u": 2.0}
    log, ref = single(tmp_path, c3["lag"], p), reference(c3["lag"], p)
    n = same_times(log, ref)
    same(log["m.x"][:n], ref["x"][:n])
    t = log.time
    np.testing.assert_allclose(log["m.x"], 2.0 + (0.5 - 2.0) * np.exp(-t / 0.1), rtol=0, atol=1e-12)


def ball_analytic(t, g, e, h0, t_kick, v_kick):
    """Height of the ball by events computed here: bounce times from the parabola, the kick at t_kick."""
    out = np.empty_like(t)
    t0, h, v, kicked = 0.0, h0, 0.0, False
    events = []
    while t0 < t[-1] and len(events) < 200:
        land = (v + math.sqrt(v * v + 2 * g * h)) / g
        if not kicked and t0 + land > t_kick:
            dt = t_kick - t0
            events.append((t0, h, v))
            h, v, t0, kicked = h + v * dt - g * dt * dt / 2, v - g * dt + v_kick, t_kick, True
            continue
        events.append((t0, h, v))
        t0, h, v = t0 + land, 0.0, e * (g * land - v)
    events.append((t0, h, v))
    for k, tk in enumerate(t):
        s, hs, vs = max((ev for ev in events if ev[0] <= tk), key=lambda ev: ev[0])
        dt = tk - s
        out[k] = hs + vs * dt - g * dt * dt / 2
    return out, events


def test_fmu_with_time_and_state_events_matches_fmpy_and_the_analytic_flight(tmp_path, c3):
    """Bounces (state events) and a kick at t = 0.7305 s (a time event between communication points)
    handled inside doStep: the same on each step as fmpy, and the height as computed here."""
    p = {"g": 9.81, "e": 0.8, "h0": 1.0, "t_kick": 0.7305, "v_kick": 1.5}
    log, ref = single(tmp_path, c3["ball"], p, stop=1.5), reference(c3["ball"], p, stop=1.5)
    n = same_times(log, ref)
    for name in ("h", "v"):
        same(log[f"m.{name}"][:n], ref[name][:n])
    np.testing.assert_array_equal(log["m.bounces"][:n], ref["bounces"][:n])
    h, events = ball_analytic(log.time, **p)
    np.testing.assert_allclose(log["m.h"], h, rtol=0, atol=1e-9)
    bounce_times = [ev[0] for ev in events[1:] if ev[1] == 0.0 and ev[0] < log.time[-1]]
    assert log["m.bounces"][-1] == len(bounce_times) >= 2


def test_integer_boolean_string_and_array_variables(tmp_path, c3):
    """Float32, Int8, Int32, UInt16, Int64, UInt8, Boolean, String and arrays: parameters set whole
    (A as nested lists) and by element (u[2]), outputs logged by element; the same as fmpy."""
    A = [[1.0, 0.5, 0.0], [0.0, 2.0, 3.0]]
    params = {"A": A, "gain": 0.1, "n": -7, "flag": True, "label": "quarter car", "u[1]": 1.5, "u[2]": -2.0}
    log = single(tmp_path, c3["types"], params)
    ref = reference(c3["types"], {"A": np.ravel(A).tolist(), "gain": 0.1, "n": -7, "flag": True,
                                  "label": "quarter car", "u": [1.5, -2.0, 0.0]})
    n = same_times(log, ref)
    for k in (1, 2):
        same(log[f"m.y[{k}]"][:n], ref["y"][:n, k - 1])
    for name in ("s", "count", "big", "label_length"):
        np.testing.assert_array_equal(log[f"m.{name}"][:n], ref[name][:n].astype(float))
    g = float(np.float32(0.1))  # a Float32 parameter
    assert log["m.y[1]"][-1] == pytest.approx(g * (1.5 - 1.0), rel=1e-15)
    assert log["m.y[2]"][-1] == pytest.approx(g * (2.0 * -2.0), rel=1e-15)
    assert log["m.s"][-1] == -7 and log["m.big"][-1] == -7e12 and log["m.label_length"][-1] == len("quarter car")
    assert log["m.count"][-1] == n - 1


def test_array_elements_and_integers_cross_connections(tmp_path, c3):
    """a.y[2] drives one element of b's input array, a.s (Int32) b's Int8 input; b's other input
    elements keep the values the orchestration set."""
    spec = {"description": "two FMI 3.0 FMUs", "instances": {
        "a": {"fmu": str(c3["types"]), "parameters": {"A": [[1, 0, 0], [0, 1, 0]], "n": 3, "flag": True,
                                                       "u[2]": 5.0}},
        "b": {"fmu": str(c3["types"]), "parameters": {"A[2,3]": 10.0, "u[1]": 1.0}}},
        "connections": [{"from": "a.y[2]", "to": "b.u[3]"}, {"from": "a.s", "to": "b.n"}],
        "sources": {"s1": {"to": "a.u[1]", "kind": "step", "value": 1.5, "at": 0.0}},
        "start_time": 0, "stop_time": 0.01, "step_size": H, "algorithm": {"name": "gauss-seidel"}}
    p = tmp_path / "two.json"
    p.write_text(json.dumps(spec))
    log = read(simulate(p, output=tmp_path / "two.mcap").log_path)
    assert log["a.y[1]"][-1] == 1.5 and log["a.y[2]"][-1] == 5.0
    assert log["b.y[1]"][-1] == 1.0 + 3 * 5.0 and log["b.y[2]"][-1] == 4.0 + 10 * 5.0
    assert log["b.s"][-1] == -3


def quarter_car(tmp_path, tyre, algorithm):
    spec = json.loads((ORCHESTRATIONS / "quarter_car_passive.json").read_text())
    spec["instances"]["tyre"]["fmu"] = str(tyre)
    spec["algorithm"] = {"name": algorithm, "extrapolation": 2}
    spec["track"]["file"] = str(ORCHESTRATIONS / spec["track"]["file"])
    spec["stop_time"] = 1.5
    p = tmp_path / f"qc_{algorithm}_{'fmi3' if tyre != 'tyre' else 'fmi2'}.json"
    p.write_text(json.dumps(spec))
    return p


@pytest.mark.parametrize("algorithm", ["auto", "jacobi", "gauss-seidel", "implicit"])
def test_quarter_car_with_an_fmi3_tyre_matches_the_all_fmi2_run(algorithm, tmp_path, c3, built_fmus):
    """The tyre as an FMI 3.0 FMU (the same equations, in C), bodies and strut cosim's FMI 2.0 FMUs:
    every logged signal as in the all-FMI 2.0 run (auto uses the tyre's impedance outputs)."""
    logs = [read(simulate(quarter_car(tmp_path, t, algorithm),
                          output=tmp_path / f"{algorithm}_{k}.mcap").log_path)
            for k, t in enumerate(("tyre", c3["tyre"]))]
    for s in ("body.top.z.a", "wheel.top.z.x", "tyre.top.z.F", "strut.top.z.F"):
        a, b = logs[0][s], logs[1][s]
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-9 * np.max(np.abs(a)))
    assert np.max(np.abs(logs[1]["body.top.z.a"])) > 5.0  # the step excited the car


@pytest.mark.parametrize("algorithm", ["auto", "implicit"])
def test_quarter_car_with_an_fmi3_tyre_by_tolerance_agrees_with_a_fine_fixed_step_run(algorithm, tmp_path, c3,
                                                                                     built_fmus):
    """FMI 3.0 tyre, FMI 2.0 bodies and strut, steps by tolerance 1e-3: RMS body acceleration and peak
    tyre force (over time) within 0.1 % of the same system at fixed 0.25 ms."""
    from cosim.review.analysis import rms

    p = quarter_car(tmp_path, c3["tyre"], algorithm)
    fine = read(simulate(p, output=tmp_path / "fine.mcap", step_size=2.5e-4).log_path)
    res = simulate(p, output=tmp_path / "tol.mcap", tolerance=1e-3)
    tol = read(res.log_path)
    assert res.stats.steps < 1.5 / 2.5e-4 / 3 and not np.allclose(np.diff(tol.time), np.diff(tol.time)[0])
    assert rms(tol["body.top.z.a"], tol.time) == pytest.approx(rms(fine["body.top.z.a"]), rel=1e-3)
    assert np.max(np.abs(tol["tyre.top.z.F"])) == pytest.approx(np.max(np.abs(fine["tyre.top.z.F"])), rel=1e-3)


def test_mixed_system_round_trips_through_ssp(tmp_path, c3, built_fmus):
    p = quarter_car(tmp_path, c3["tyre"], "gauss-seidel")
    ssp = tmp_path / "qc.ssp"
    assert cosim_cli("export-ssp", p, "-o", ssp).returncode == 0
    with zipfile.ZipFile(ssp) as z:
        fmus = [n for n in z.namelist() if n.endswith(".fmu")]
        assert len(fmus) == 3  # mass, strut (FMI 2.0) and the FMI 3.0 tyre
    direct = read(simulate(p, output=tmp_path / "direct.mcap").log_path)
    r = cosim_cli("run", ssp, "-o", tmp_path / "via_ssp.mcap")
    assert r.returncode == 0, r.stderr
    via = read(tmp_path / "via_ssp.mcap")
    np.testing.assert_array_equal(via["body.top.z.a"], direct["body.top.z.a"])


def test_array_parameters_survive_ssp_as_elements(tmp_path, c3):
    spec = {"description": "types", "instances": {"m": {"fmu": str(c3["types"]), "parameters": {
        "A": [[2, 0, 0], [0, 0, 1]], "u[1]": 3.0, "u[3]": 4.0}}},
        "connections": [], "start_time": 0.0, "stop_time": 0.01, "step_size": H, "algorithm": "jacobi"}
    p = tmp_path / "arr.json"
    p.write_text(json.dumps(spec))
    assert cosim_cli("export-ssp", p, "-o", tmp_path / "arr.ssp").returncode == 0
    r = cosim_cli("run", tmp_path / "arr.ssp", "-o", tmp_path / "arr.mcap")
    assert r.returncode == 0, r.stderr
    log = read(tmp_path / "arr.mcap")
    assert log["m.y[1]"][-1] == 6.0 and log["m.y[2]"][-1] == 4.0


def test_implicit_master_refuses_an_fmi3_fmu_without_state_save(tmp_path, c3):
    spec = {"description": "lag", "instances": {"m": {"fmu": str(c3["lag_nostate"]), "parameters": {"u": 1.0}}},
            "connections": [], "start_time": 0.0, "stop_time": 0.1, "step_size": H, "algorithm": "implicit"}
    p = tmp_path / "nostate.json"
    p.write_text(json.dumps(spec))
    r = cosim_cli("run", p, "-o", tmp_path / "n.mcap")
    assert r.returncode == 2
    line = r.stderr.strip()
    assert len(line.splitlines()) == 1 and "instances.m" in line and "canGetAndSetFMUState is false" in line
    # the explicit masters need no state save: the same on each step as fmpy
    assert cosim_cli("run", p, "--algorithm", "jacobi", "-o", tmp_path / "j.mcap").returncode == 0
    ref = fmpy.simulate_fmu(str(c3["lag_nostate"]), stop_time=0.1, step_size=H, output_interval=H,
                            start_values={"u": 1.0})
    log = read(tmp_path / "j.mcap")
    same(log["m.x"], ref["x"])
    assert log["m.x"][-1] == pytest.approx(1.0 - np.exp(-0.1), rel=1e-12)


def rewritten(src, dest, edit):
    """A copy of an FMU whose modelDescription.xml is edited (the binary unchanged)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dest, "w") as zout:
        for item in zin.namelist():
            data = zin.read(item)
            zout.writestr(item, edit(data.decode()).encode() if item == "modelDescription.xml" else data)
    return dest


def test_what_cosim_cannot_run_is_refused_naming_the_capability(tmp_path, c3):
    me = rewritten(c3["lag"], tmp_path / "me.fmu", lambda x: x.replace("<CoSimulation", "<ModelExchange").replace(
        ' canHandleVariableCommunicationStepSize="true"', "").replace(' hasEventMode="false"', ""))
    clocked = rewritten(c3["lag"], tmp_path / "clock.fmu", lambda x: x.replace(
        "<Float64 name=\"u\"", '<Clock name="tick" valueReference="9" causality="input" intervalVariability="triggered"/>'
        "\n    <Float64 name=\"u\""))
    cases = [(me, "no co-simulation interface (model exchange only)"),
             (clocked, "tick is a clock; clocks need event mode or scheduled execution")]
    for fmu, expected in cases:
        spec = {"description": "x", "instances": {"m": {"fmu": str(fmu)}}, "connections": [],
                "start_time": 0.0, "stop_time": 0.1, "step_size": H, "algorithm": "jacobi"}
        p = tmp_path / f"{fmu.stem}.json"
        p.write_text(json.dumps(spec))
        r = cosim_cli("run", p, "-o", tmp_path / f"{fmu.stem}.mcap")
        assert r.returncode == 2, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and expected in r.stderr, r.stderr


def test_bad_array_parameters_and_string_connections_are_one_line(tmp_path, c3):
    base = {"description": "types", "instances": {"a": {"fmu": str(c3["types"])}, "b": {"fmu": str(c3["types"])}},
            "connections": [], "start_time": 0.0, "stop_time": 0.01, "step_size": H, "algorithm": "jacobi"}
    shape = "a.A is 2 x 3: give nested lists of that shape (by row) or 6 values in a flat list; got "
    cases = [({"A": [1, 2, 3]}, [], shape + "3 values"),
             ({"A": [[1, 2], [3, 4], [5, 6]]}, [], shape + "3 x 2"),  # transposed
             ({"A": [[[1, 2, 3]], [4, 5, 6]]}, [], shape + "ragged lists"),
             ({"A": [[1, 2, 3], [4, 5, "x"]]}, [], "expected Real values for a.A, got 'x' for A[2,3]"),
             ({"u[4]": 1.0}, [], "'a' has no parameter 'u[4]'"),
             ({"n": 200}, [], "a.n is Int8: 200 is outside -128 to 127"),
             ({"gain": 1e40}, [], "a.gain is a Float32; 1e+40 is beyond its range"),
             ({}, [{"from": "a.label", "to": "b.label"}], "is not an input")]
    for k, (params, conns, expected) in enumerate(cases):
        spec = json.loads(json.dumps(base))
        spec["instances"]["a"]["parameters"] = params
        spec["connections"] = conns
        p = tmp_path / f"bad{k}.json"
        p.write_text(json.dumps(spec))
        with pytest.raises(CosimError, match=None) as e:
            simulate(p, log=False)
        assert expected in str(e.value) and "\n" not in str(e.value), str(e.value)


def test_structural_and_binary_parameters_are_refused_by_name(tmp_path, c3):
    extra = ('<UInt64 name="N" valueReference="20" causality="structuralParameter" variability="fixed" start="3"/>'
             '<Binary name="blob" valueReference="21" causality="parameter" variability="fixed">'
             '<Start value="00ff"/></Binary>\n    <Float64 name="u"')
    fmu = rewritten(c3["types"], tmp_path / "extra.fmu", lambda x: x.replace('<Float64 name="u"', extra, 1))
    for params, expected in (({"N": 4}, "m.N is a structural parameter"),
                             ({"blob": "0a"}, "m.blob is a Binary variable")):
        spec = {"description": "x", "instances": {"m": {"fmu": str(fmu), "parameters": params}}, "connections": [],
                "start_time": 0.0, "stop_time": 0.01, "step_size": H, "algorithm": "jacobi"}
        p = tmp_path / "extra.json"
        p.write_text(json.dumps(spec))
        r = cosim_cli("run", p, "-o", tmp_path / "x.mcap")
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and expected in r.stderr, r.stderr
    spec["instances"]["m"]["parameters"] = {"gain": 2.0}  # the unset Binary parameter does not stop a run
    p.write_text(json.dumps(spec))
    r = cosim_cli("run", p, "-o", tmp_path / "ok.mcap")
    assert r.returncode == 0, r.stderr


REFERENCE = Path(__file__).parent / "data" / "reference_fmus"
# inputs and parameters given to both cosim and fmpy (the rest at their start values)
REFERENCE_VALUES = {
    "Feedthrough": {"Float64_continuous_input": 1.5, "Float32_discrete_input": 0.25, "Int8_input": -3,
                    "UInt16_input": 7, "Int32_input": -4, "Int64_input": 123456789, "UInt64_input": 5,
                    "Boolean_input": True, "Enumeration_input": 2, "Float64_tunable_parameter": 2.5},
    "StateSpace": {"u": [1.0, 2.0, 3.5], "x0": [0.5, 0.0, -1.0]},
    "Dahlquist": {"k": 2.0}, "VanDerPol": {"mu": 1.5}, "BouncingBall": {"e": 0.6}}


@pytest.mark.parametrize("fmu", sorted(REFERENCE.glob("fmi*/*.fmu")), ids=lambda p: f"{p.parent.name}-{p.stem}")
def test_reference_fmus_match_fmpy_on_the_same_step(fmu, tmp_path):
    """Every output of the Modelica Association's Reference FMUs (FMI 3.0 and 2.0), as cosim runs
    them, equals fmpy.simulate_fmu's on the FMU's own default step."""
    md = fmpy.read_model_description(str(fmu))
    names = {v.name for v in md.modelVariables}
    values = {k: v for k, v in REFERENCE_VALUES.get(fmu.stem, {}).items() if k in names}
    de = md.defaultExperiment
    h = float(de.stepSize) if de and de.stepSize else 0.01
    stop = float(de.stopTime) if de and de.stopTime else 2.0
    spec = {"description": fmu.stem, "instances": {"m": {"fmu": str(fmu), "parameters": values}},
            "connections": [], "start_time": 0.0, "stop_time": stop, "step_size": h, "algorithm": "jacobi"}
    p = tmp_path / "ref.json"
    p.write_text(json.dumps(spec))
    res = simulate(p, output=tmp_path / "ref.mcap")
    log = read(res.log_path)
    ref = fmpy.simulate_fmu(str(fmu), start_time=0.0, stop_time=stop, step_size=h, output_interval=h,
                            start_values=values, fmi_type="CoSimulation")
    assert len(log.time) == len(ref)
    np.testing.assert_allclose(log.time, ref["time"], rtol=0, atol=1e-9)
    # Stair asks to terminate at 9 s (of 10): the run ends there as a finished run, as fmpy's does
    assert bool(res.stats.ended) == (ref["time"][-1] < stop - h / 2)
    compared = 0
    for name in ref.dtype.names[1:]:
        col = np.asarray(ref[name], dtype=float)
        for k, column in enumerate(col.T if col.ndim == 2 else [col]):
            signal = f"m.{name}[{k + 1}]" if col.ndim == 2 else f"m.{name}"
            np.testing.assert_array_equal(log[signal], column, err_msg=signal)
            compared += 1
    assert compared >= 1
    moving = [s for s in log.signals if s.startswith("m.") and np.ptp(log[s]) > 0]
    assert moving or fmu.stem == "Feedthrough", "the run shows no dynamics"


def test_reference_fmus_connect_across_fmi_versions_and_roll_back(tmp_path):
    """FMI 2.0 Dahlquist drives the FMI 3.0 Feedthrough, whose Float64, Int32 and Boolean outputs drive
    the FMI 2.0 Feedthrough; under the implicit master (every step saved and restored in all three):
    Dahlquist as it runs alone in fmpy, each feedthrough copying its input on the same step."""
    dahlquist = REFERENCE / "fmi2" / "Dahlquist.fmu"
    spec = {"description": "mixed reference FMUs", "instances": {
        "d": {"fmu": str(dahlquist), "parameters": {"k": 2.0}},
        "f": {"fmu": str(REFERENCE / "fmi3" / "Feedthrough.fmu"), "parameters": {"Int32_input": -4,
                                                                                "Boolean_input": True}},
        "g": {"fmu": str(REFERENCE / "fmi2" / "Feedthrough.fmu")}},
        "connections": [{"from": "d.x", "to": "f.Float64_continuous_input"},
                        {"from": "f.Float64_continuous_output", "to": "g.Float64_continuous_input"},
                        {"from": "f.Int32_output", "to": "g.Int32_input"},
                        {"from": "f.Boolean_output", "to": "g.Boolean_input"}],
        "start_time": 0.0, "stop_time": 1.0, "step_size": 0.1, "algorithm": "implicit"}
    p = tmp_path / "mixed.json"
    p.write_text(json.dumps(spec))
    log = read(simulate(p, output=tmp_path / "mixed.mcap").log_path)
    alone = fmpy.simulate_fmu(str(dahlquist), stop_time=1.0, step_size=0.1, output_interval=0.1,
                              start_values={"k": 2.0}, fmi_type="CoSimulation")
    np.testing.assert_allclose(log["d.x"], alone["x"], rtol=1e-12)
    assert np.ptp(log["d.x"]) > 0.5
    np.testing.assert_array_equal(log["f.Float64_continuous_output"], log["d.x"])
    np.testing.assert_array_equal(log["g.Float64_continuous_output"], log["d.x"])
    assert np.all(log["g.Int32_output"] == -4) and np.all(log["g.Boolean_output"] == 1.0)


@pytest.mark.parametrize("algorithm", ["auto", "jacobi", "gauss-seidel", "implicit"])
def test_mixed_reference_fmus_by_tolerance_agree_with_a_fine_fixed_step_run(algorithm, tmp_path):
    """The same chain (FMI 2.0 Dahlquist → FMI 3.0 → FMI 2.0 Feedthrough) by tolerance 1e-3.  Dahlquist
    integrates with its own fixed Euler step of 0.1 s whatever the communication step, so x is a
    staircase: (1 - 0.1 k)^n after n of its steps.  At the points the run by tolerance logs, x and both
    copies equal that staircase and the fine fixed-step run's value there (the latest fine point, 1 ms
    apart); the jumps do not grind the step down (a jump is a discontinuity, not an error to resolve)."""
    spec = {"description": "mixed reference FMUs", "instances": {
        "d": {"fmu": str(REFERENCE / "fmi2" / "Dahlquist.fmu"), "parameters": {"k": 2.0}},
        "f": {"fmu": str(REFERENCE / "fmi3" / "Feedthrough.fmu")},
        "g": {"fmu": str(REFERENCE / "fmi2" / "Feedthrough.fmu")}},
        "connections": [{"from": "d.x", "to": "f.Float64_continuous_input"},
                        {"from": "f.Float64_continuous_output", "to": "g.Float64_continuous_input"}],
        "start_time": 0.0, "stop_time": 1.0, "step_size": 0.01, "algorithm": algorithm}
    p = tmp_path / "mixed.json"
    p.write_text(json.dumps(spec))
    fine = read(simulate(p, output=tmp_path / "fine.mcap", step_size=1e-3).log_path)
    res = simulate(p, output=tmp_path / "tol.mcap", tolerance=1e-3)
    tol = read(res.log_path)
    assert tol.time[-1] == pytest.approx(1.0) and np.ptp(np.diff(tol.time)) > 0
    # Dahlquist takes its step at any communication point within its isClose window (1e-5 s) of k·0.1 s:
    # points that close to a jump may show either side of it
    clear = np.abs(tol.time / 0.1 - np.round(tol.time / 0.1)) * 0.1 > 2e-5
    t = tol.time[clear]
    assert clear.sum() > 0.8 * clear.size
    staircase = (1.0 - 0.1 * 2.0) ** np.floor(t / 0.1)  # after Dahlquist's own steps by each time
    latest_fine = np.searchsorted(fine.time, t + 1e-9, side="right") - 1
    for s in ("d.x", "f.Float64_continuous_output", "g.Float64_continuous_output"):
        np.testing.assert_allclose(tol[s][clear], staircase, rtol=1e-12, err_msg=s)
        np.testing.assert_allclose(tol[s][clear], fine[s][latest_fine], rtol=1e-12, err_msg=s)
    assert res.stats.steps < 400  # 659 when each of the ten jumps held the step at 13 µs for 50 steps



def test_an_fmu_without_a_binary_for_this_machine_is_one_line(tmp_path, c3):
    for src, folder in ((c3["lag"], "x86_64-linux"), (REFERENCE / "fmi2" / "Stair.fmu", "linux64")):
        dest = tmp_path / f"nobin_{src.stem}.fmu"
        with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dest, "w") as zout:
            for item in zin.namelist():
                if not item.startswith(f"binaries/{folder}/"):
                    zout.writestr(item, zin.read(item))
        spec = {"description": "x", "instances": {"m": {"fmu": str(dest)}}, "connections": [],
                "start_time": 0.0, "stop_time": 0.1, "step_size": H, "algorithm": "jacobi"}
        p = tmp_path / f"{dest.stem}.json"
        p.write_text(json.dumps(spec))
        r = cosim_cli("run", p, "-o", tmp_path / "x.mcap")
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert f"no binaries/{folder}/" in r.stderr and "Traceback" not in r.stderr
        # packaging needs no binary for this machine (an SSP for a user on another platform)
        assert cosim_cli("export-ssp", p, "-o", tmp_path / f"{dest.stem}.ssp").returncode == 0


def test_array_parameters_from_the_command_line(tmp_path):
    """--set takes a whole array as a JSON list and an element by its index (applied in that order)."""
    fmu = REFERENCE / "fmi3" / "StateSpace.fmu"
    spec = {"description": "state space", "instances": {"s": {"fmu": str(fmu)}}, "connections": [],
            "start_time": 0.0, "stop_time": 0.02, "step_size": 0.01, "algorithm": "jacobi"}
    p = tmp_path / "ss.json"
    p.write_text(json.dumps(spec))
    out = tmp_path / "ss.mcap"
    r = cosim_cli("run", p, "--set", "s.x0=[0, 0, 0]", "--set", "s.u=[1, 2, 3]", "--set", "s.u[2]=7", "-o", out)
    assert r.returncode == 0, r.stderr
    ref = fmpy.simulate_fmu(str(fmu), stop_time=0.02, step_size=0.01, output_interval=0.01,
                            start_values={"x0": [0.0, 0.0, 0.0], "u": [1.0, 7.0, 3.0]})
    log = read(out)
    for k in (1, 2, 3):
        np.testing.assert_array_equal(log[f"s.y[{k}]"], ref["y"][:, k - 1])
    r = cosim_cli("run", p, "--set", "s.u=[1, 2]", "-o", tmp_path / "bad.mcap")
    assert r.returncode == 2 and "s.u is 3: give nested lists of that shape (by row) or 3 values" in r.stderr


def test_the_reference_stair_ends_the_run_when_it_asks_to(tmp_path):
    fmu = REFERENCE / "fmi3" / "Stair.fmu"
    spec = {"description": "stair", "instances": {"m": {"fmu": str(fmu)}}, "connections": [],
            "start_time": 0.0, "stop_time": 12.0, "step_size": 0.2, "algorithm": "implicit"}
    p = tmp_path / "stair.json"
    p.write_text(json.dumps(spec))
    out = tmp_path / "stair.mcap"
    r = cosim_cli("run", p, "-o", out)
    assert r.returncode == 0, r.stderr
    assert "m asked to end the simulation at t = 9 s" in r.stdout
    log = read(out)
    assert log.time[-1] == pytest.approx(9.0) and log["m.counter"][-1] == 10
    assert log.complete and log.status.reason == "ended early: m asked to end the simulation at t = 9 s"
    # a stop time between communication points: the FMU's time and the log's last point both said
    r = cosim_cli("run", p, "--stop-time", "9.1", "--step-size", "0.4", "--algorithm", "jacobi", "-o", out)
    assert r.returncode == 0, r.stderr
    assert "at t = 9 s; the log ends at the communication point t = 9.1 s" in r.stdout, r.stdout


def test_array_elements_driven_from_several_places_keep_their_values(tmp_path):
    """StateSpace as dx/dt = -x + u, y = x: u[1] from a continuous output, u[2] from a discrete one
    (held: set at the evaluation only), u[3] from the orchestration. y[2], y[3] must be those of
    StateSpace run alone by fmpy with u = (·, 5, 0.5) under every algorithm."""
    eye = [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]
    neg = [[-1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]]
    zero = [[0.0] * 3] * 3
    ss = {"A": neg, "B": eye, "C": eye, "D": zero, "x0": [0.0, 0.0, 0.0]}
    for algorithm in ("jacobi", "gauss-seidel", "implicit"):
        spec = {"description": "state space fed from two FMUs", "instances": {
            "d": {"fmu": str(REFERENCE / "fmi3" / "Dahlquist.fmu")},
            "f": {"fmu": str(REFERENCE / "fmi3" / "Feedthrough.fmu"), "parameters": {"Float64_discrete_input": 5.0}},
            "s": {"fmu": str(REFERENCE / "fmi3" / "StateSpace.fmu"), "parameters": {**ss, "u[3]": 0.5}}},
            "connections": [{"from": "d.x", "to": "s.u[1]"}, {"from": "f.Float64_discrete_output", "to": "s.u[2]"}],
            "start_time": 0.0, "stop_time": 1.0, "step_size": 0.01, "algorithm": algorithm}
        p = tmp_path / f"ss_{algorithm}.json"
        p.write_text(json.dumps(spec))
        log = read(simulate(p, output=tmp_path / f"ss_{algorithm}.mcap").log_path)
        alone = fmpy.simulate_fmu(str(REFERENCE / "fmi3" / "StateSpace.fmu"), stop_time=1.0, step_size=0.01,
                                  output_interval=0.01, start_values={
                                      **{k: np.ravel(v).tolist() for k, v in ss.items()}, "u": [0.0, 5.0, 0.5]})
        for k in (2, 3):
            np.testing.assert_allclose(log[f"s.y[{k}]"], alone["y"][:, k - 1], rtol=1e-12, atol=1e-12,
                                       err_msg=f"{algorithm} y[{k}]")
        assert log["s.y[2]"][-1] == pytest.approx(5 * (1 - np.exp(-1.0)), rel=2e-2)


def test_integers_outside_their_fmi_type_are_refused(tmp_path):
    """A parameter beyond 2^53 (Int64) or outside its type is refused before the run; a connected
    value outside the input's type (Int32 -1 into a UInt8) stops the run naming the signal."""
    ft3 = str(REFERENCE / "fmi3" / "Feedthrough.fmu")
    for params, expected in (({"Int64_input": 2 ** 63 - 1}, "cosim carries integers exactly up to 2^53"),
                             ({"UInt8_input": 300}, "f.UInt8_input is UInt8: 300 is outside 0 to 255")):
        spec = {"description": "x", "instances": {"f": {"fmu": ft3, "parameters": params}}, "connections": [],
                "start_time": 0.0, "stop_time": 0.1, "step_size": 0.01, "algorithm": "jacobi"}
        p = tmp_path / "ints.json"
        p.write_text(json.dumps(spec))
        r = cosim_cli("run", p, "-o", tmp_path / "i.mcap")
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and expected in r.stderr, r.stderr
    spec = {"description": "x", "instances": {"a": {"fmu": ft3, "parameters": {"Int32_input": -1}},
                                              "b": {"fmu": ft3}},
            "connections": [{"from": "a.Int32_output", "to": "b.UInt8_input"}],
            "start_time": 0.0, "stop_time": 0.1, "step_size": 0.01, "algorithm": "jacobi"}
    p.write_text(json.dumps(spec))
    r = cosim_cli("run", p, "-o", tmp_path / "c.mcap")
    assert r.returncode == 3, r.stderr
    assert "UInt8_input = -1 is outside the range of UInt8 (0 to 255)" in r.stderr, r.stderr


def test_bracketed_signal_names_are_selected_exactly(tmp_path):
    fmu = REFERENCE / "fmi3" / "StateSpace.fmu"
    spec = {"description": "state space", "instances": {"s": {"fmu": str(fmu), "parameters": {"u": [1, 2, 3]}}},
            "connections": [], "start_time": 0.0, "stop_time": 0.1, "step_size": 0.01, "algorithm": "jacobi",
            "log": {"signals": ["s.y[2]"]}}
    p = tmp_path / "ss.json"
    p.write_text(json.dumps(spec))
    out = tmp_path / "ss.mcap"
    log = read(simulate(p, output=out).log_path)
    assert [n for n in log.signals if n.startswith("s.")] == ["s.y[2]"]
    r = cosim_cli("metrics", out, "--metrics", "rms:s.y[2]", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)[0]["value"] == pytest.approx(np.sqrt(np.mean(log["s.y[2]"] ** 2)), rel=1e-12)
    assert cosim_cli("plot", out, "--signals", "s.y[2]", "-o", tmp_path / "p.png").returncode == 0
    assert cosim_cli("compare", out, out).returncode == 0
    params = json.loads(log.metadata["cosim"]["parameters"])["s"]
    assert params["u[3]"] == 3  # the whole array given is in the log as its elements, with the start values


def test_set_reads_json_only_for_arrays(tmp_path):
    """A String value that starts with '[' stays a string; only an array parameter reads a JSON list."""
    ft = REFERENCE / "fmi3" / "Feedthrough.fmu"
    spec = {"description": "x", "instances": {"f": {"fmu": str(ft)}}, "connections": [],
            "start_time": 0.0, "stop_time": 0.02, "step_size": 0.01, "algorithm": "jacobi"}
    p = tmp_path / "ft.json"
    p.write_text(json.dumps(spec))
    out = tmp_path / "ft.mcap"
    r = cosim_cli("run", p, "--set", "f.String_input=[tag] hello", "-o", out)
    assert r.returncode == 0, r.stderr
    assert json.loads(read(out).metadata["cosim"]["parameters"])["f"]["String_input"] == "[tag] hello"


def test_malformed_json_lists_in_set_are_one_line(tmp_path):
    fmu = REFERENCE / "fmi3" / "StateSpace.fmu"
    spec = {"description": "state space", "instances": {"s": {"fmu": str(fmu)}}, "connections": [],
            "start_time": 0.0, "stop_time": 0.1, "step_size": 0.01, "algorithm": "jacobi"}
    p = tmp_path / "ss.json"
    p.write_text(json.dumps(spec))
    r = cosim_cli("run", p, "--set", "s.u=[1, 2", "-o", tmp_path / "x.mcap")
    assert r.returncode == 2 and "is not a JSON list" in r.stderr and len(r.stderr.strip().splitlines()) == 1
