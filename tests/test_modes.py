"""Modal identification from co-simulated one-wheel-train responses against the 000 paper's
minimum damping ratios, and J1 in the review."""
import json

import numpy as np
import pytest

from conftest import ORCH, cosim_cli
from cosim.review.analysis import identify_modes

import reference

PAPER_ZETA_MIN = {"A2": 0.20231, "B1": 0.21168, "B2": 0.21173, "B3": 0.31595}


@pytest.mark.parametrize("name", list(PAPER_ZETA_MIN))
def test_modes_give_the_papers_minimum_damping_ratio(name, tmp_path, built_fmus):
    """Rail-step response, 2 s.  h = 5e-5 s rather than the orchestrations' 1e-4 s: at 1e-4 s the
    761 Hz wheel-rail mode has ωh = 0.48 and the co-simulation's own time discretisation (forces
    held at mid-step: average acceleration) lowers its frequency by 1.7 % and its damping by 3.5 %."""
    out = tmp_path / f"{name}.mcap"
    r = cosim_cli("run", ORCH / f"one_wheel_train_{name}.json", "--step-size", "5e-5", "--stop-time", "2",
                  "-o", out, "-q")
    assert r.returncode == 0, r.stderr
    r = cosim_cli("modes", out, "--signals", "body.top.z.v", "bogie.top.z.v", "wheel.top.z.v", "--json")
    assert r.returncode == 0, r.stderr
    z_min = json.loads(r.stdout)["min_damping_ratio"]
    assert abs(z_min - PAPER_ZETA_MIN[name]) / PAPER_ZETA_MIN[name] < 0.02, z_min


def _strut(name, inst):
    p = json.loads((ORCH / f"one_wheel_train_{name}.json").read_text())["instances"][inst]["parameters"]
    return {"network": p["network"], "k": p["k"], "c": p["c"], "b": p.get("b", 0.0)}


@pytest.mark.parametrize("name", ["A2", "A3", "B1", "B2", "B3"])
def test_modes_of_a_run_by_tolerance_give_the_monolithic_minimum_damping_ratio(name, tmp_path, built_fmus):
    """The rail step by tolerance (1e-3; the orchestration's step only the first): on the run's uneven
    points ``cosim modes`` cuts the realisation at that tolerance, and ζ_min is within 2 % of the
    monolithic model's eigenvalues (at ERA's default 1e-6 the B layouts gave 0.0003-0.11 for 0.21-0.32).
    A1 is left out: its run by tolerance damps the 2.7 Hz body mode by +10 % (the error scale of each
    force is its largest, the rail impulse's, so the later body motion is held to a looser tolerance)."""
    out = tmp_path / f"{name}.mcap"
    r = cosim_cli("run", ORCH / f"one_wheel_train_{name}.json", "--tolerance", "1e-3", "-o", out, "-q")
    assert r.returncode == 0, r.stderr
    r = cosim_cli("modes", out, "--signals", "body.top.z.v", "bogie.top.z.v", "wheel.top.z.v", "--json")
    assert r.returncode == 0, r.stderr
    lam = np.linalg.eigvals(reference.one_wheel_train_matrix(_strut(name, "q1"), _strut(name, "q2")))
    osc = lam[np.abs(lam.imag) > 1e-6]
    want = float(np.min(-osc.real / np.abs(osc)))
    assert json.loads(r.stdout)["min_damping_ratio"] == pytest.approx(want, rel=0.02)


def test_era_recovers_known_modes_exactly():
    """Two damped modes (2 Hz, ζ 0.05 and 300 Hz, ζ 0.2) written here: the identified values match."""
    t = np.arange(0, 3, 1e-4)
    modes = [(2.0, 0.05), (300.0, 0.2)]
    y = sum(np.exp(-z * 2 * np.pi * f * t) * np.cos(2 * np.pi * f * np.sqrt(1 - z * z) * t + k)
            for k, (f, z) in enumerate(modes))
    y2 = sum((k + 1) * np.exp(-z * 2 * np.pi * f * t) * np.sin(2 * np.pi * f * np.sqrt(1 - z * z) * t)
             for k, (f, z) in enumerate(modes))
    found = identify_modes(t, np.column_stack([y, y2]))
    for f, z in modes:
        m = min(found, key=lambda m: abs(m["frequency_hz"] - f))
        assert m["frequency_hz"] == pytest.approx(f, rel=1e-4) and m["damping_ratio"] == pytest.approx(z, rel=1e-3)


def test_review_reports_j1(tmp_path, built_fmus):
    """J1 of a co-simulated rail-step response against the monolithic model's RMS body acceleration
    (h = 5e-5 s: the step excites the 761 Hz wheel-rail mode, see above)."""
    out = tmp_path / "b3.mcap"
    r = cosim_cli("run", ORCH / "one_wheel_train_B3.json", "--stop-time", "1", "--step-size", "5e-5",
                  "-o", out, "-q")
    assert r.returncode == 0, r.stderr
    r = cosim_cli("review", out, "--json")
    j1 = json.loads(r.stdout)["metrics"]["J1"]["value"]
    t = np.arange(0, 1 + 1e-9, 5e-5)
    q1 = {"network": "S1", "k": 141e3, "c": 8.87e3}
    q2 = {"network": "S3", "k": 1800e3, "c": 399.33e3, "b": 61873.0}
    _, acc = reference.one_wheel_train(q1, q2, t)
    assert j1 == pytest.approx(np.sqrt(np.mean(acc ** 2)), rel=0.005)
