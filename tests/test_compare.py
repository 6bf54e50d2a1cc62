"""cosim compare: runs side by side on a common grid."""
import json

import numpy as np
import pytest

from conftest import ORCH, cosim_cli
from cosim.logs import read


def test_compare_reports_the_rms_change_computed_from_the_logs(tmp_path, built_fmus):
    a, b = tmp_path / "passive.mcap", tmp_path / "inerter.mcap"
    for orch, out in (("quarter_car_passive.json", a), ("quarter_car_parallel_inerter.json", b)):
        r = cosim_cli("run", ORCH / orch, "-o", out, "-q")
        assert r.returncode == 0, r.stderr
    r = cosim_cli("compare", a, b, "--signals", "body.top.z.a", "--json")
    assert r.returncode == 0, r.stderr
    rows = {row["run"]: row for row in json.loads(r.stdout)}
    pa, pb = read(a)["body.top.z.a"], read(b)["body.top.z.a"]
    direct = 100 * (np.sqrt(np.mean(pb ** 2)) - np.sqrt(np.mean(pa ** 2))) / np.sqrt(np.mean(pa ** 2))
    assert rows[str(b)]["change_pct"] == pytest.approx(direct, rel=1e-9)
    assert rows[str(b)]["rms_difference"] == pytest.approx(np.sqrt(np.mean((pb - pa) ** 2)), rel=1e-9)
    assert direct == pytest.approx(-2.03, abs=0.1)  # the 001 paper's Table 2
    for style in ("--csv", "--markdown"):
        r = cosim_cli("compare", a, b, "--signals", "body.*", style)
        assert r.returncode == 0 and "body.top.z.a" in r.stdout


def test_compare_aligns_runs_with_different_steps(tmp_path, built_fmus):
    a, b = tmp_path / "h1.mcap", tmp_path / "h05.mcap"
    assert cosim_cli("run", ORCH / "quarter_car_passive.json", "-o", a, "-q").returncode == 0
    assert cosim_cli("run", ORCH / "quarter_car_passive.json", "-o", b, "-q", "--step-size", "5e-4").returncode == 0
    r = cosim_cli("compare", a, b, "--signals", "strut.deflection", "--json")
    rows = json.loads(r.stdout)
    assert len(rows) == 2 and rows[1]["rms_difference"] < 0.005 * rows[0]["rms"]
    r = cosim_cli("compare", a, b, "--signals", "nothing.*")
    assert r.returncode == 2 and "no signal" in r.stderr
