"""Every quarter-car orchestration against a monolithic reference of the same equations."""
import json

import numpy as np
import pytest

from conftest import ORCH
from cosim.logs import read
from cosim.run import simulate

import reference


def rms(x):
    return float(np.sqrt(np.mean(np.asarray(x) ** 2)))


def params(orch_file, sets=()):
    raw = json.loads((ORCH / orch_file).read_text())
    p = {i: dict(spec.get("parameters", {})) for i, spec in raw["instances"].items()}
    for s in sets:
        k, v = s.split("=")
        i, n = k.split(".")
        p[i][n] = float(v)
    return p


def reference_for(orch_file, t, sets=()):
    p = params(orch_file, sets)
    ms, mu, kt = p["body"]["m"], p["wheel"]["m"], p["tyre"]["k"]
    s = p["strut"]
    net = s.get("network", "S2")
    if s.get("mode") == "skyhook":
        return reference.skyhook(ms, mu, s["k"], s["c_max"], s["c_min"], s.get("b", 0.0), kt, 0.1, t)
    if net in ("S3", "series_inerter"):
        return reference.series(ms, mu, s["k"], s["c"], s["b"], kt, 0.1, t)
    return reference.parallel(ms, mu, s["k"], s["c"], s.get("b", 0.0) if net == "S2" else 0.0, kt, 0.1, t)


def compare(orch_file, tmp_path, sets=(), step=None, **kw):
    res = simulate(ORCH / orch_file, output=tmp_path / "run.mcap", sets=list(sets), step_size=step, **kw)
    log = read(res.log_path)
    t = log.time
    acc_ref, defl_ref = reference_for(orch_file, t, [s for s in sets if "network" not in s])
    acc, defl = log["body.top.z.a"], log["strut.deflection"]
    e_rms = abs(rms(acc) - rms(acc_ref)) / rms(acc_ref)
    e_peak = abs(np.max(np.abs(defl)) - np.max(np.abs(defl_ref))) / np.max(np.abs(defl_ref))
    return e_rms, e_peak, log


QUARTER_CARS = ["quarter_car_passive.json", "quarter_car_parallel_inerter.json", "quarter_car_skyhook.json",
                "quarter_car_series_inerter.json"]


@pytest.mark.parametrize("orch_file", QUARTER_CARS)
def test_orchestration_matches_monolithic_reference(orch_file, tmp_path, built_fmus):
    e_rms, e_peak, log = compare(orch_file, tmp_path)
    assert e_rms < 0.005, f"RMS sprung acceleration off by {100 * e_rms:.3f} %"
    assert e_peak < 0.005, f"peak suspension deflection off by {100 * e_peak:.3f} %"
    assert log.time[-1] == pytest.approx(5.0)


CHANGES = ["body.m=400", "wheel.m=50", "strut.k=30000", "strut.c=1200", "strut.b=10"]


@pytest.mark.parametrize("orch_file", ["quarter_car_parallel_inerter.json", "quarter_car_series_inerter.json"])
def test_matches_reference_after_set_and_step_change(orch_file, tmp_path, built_fmus):
    sets = CHANGES if "parallel" in orch_file else ["body.m=300", "wheel.m=40", "strut.k=100000",
                                                    "strut.c=3000", "strut.b=150"]
    e_rms, e_peak, _ = compare(orch_file, tmp_path, sets=sets, step=5e-4)
    assert e_rms < 0.005 and e_peak < 0.005, (e_rms, e_peak)


def test_skyhook_switches_between_its_two_dampings(tmp_path, built_fmus):
    res = simulate(ORCH / "quarter_car_skyhook.json", output=tmp_path / "s.mcap")
    c = read(res.log_path)["strut.c_active"]
    assert set(np.unique(c)) == {900.0, 1500.0}


def test_inerter_reduces_rms_sprung_acceleration_like_the_paper(tmp_path, built_fmus):
    """001 Table 2: b = 6 kg lowers the RMS sprung acceleration by 2.03 % on the step."""
    a = [rms(read(simulate(ORCH / f, output=tmp_path / f"{f}.mcap").log_path)["body.top.z.a"])
         for f in ("quarter_car_passive.json", "quarter_car_parallel_inerter.json")]
    change = 100 * (a[1] - a[0]) / a[0]
    assert change == pytest.approx(-2.03, abs=0.1)


@pytest.mark.parametrize("b,stable", [(35.0, True), (45.0, False)])
def test_explicit_stability_limit_of_the_inerter_loop(b, stable, tmp_path, built_fmus):
    """With the torn acceleration held (extrapolation 0) the loop a → F → a has gain
    b (1/m_s + 1/m_u): stable below 1, i.e. b < 39.7 kg on the 001 quarter car."""
    limit = 1.0 / (1 / 317.5 + 1 / 45.4)
    assert (b < limit) == stable
    from conftest import cosim_cli

    r = cosim_cli("run", ORCH / "quarter_car_parallel_inerter.json", "--no-log", "--set", f"strut.b={b}",
                  "--extrapolation", "0", "--algorithm", "jacobi")
    assert (r.returncode == 0) == stable, r.stderr
    if not stable:
        assert "diverging" in r.stderr or "non-finite" in r.stderr
