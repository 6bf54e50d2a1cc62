"""Trust: every mistake explained in one line, no data destroyed, partial logs standard tools read.

Each test reproduces one finding of the trust review (issue 15) with the real command line.
"""
import json
import shutil

import pytest

from conftest import ORCH, cosim_cli


def one_line_error(r, code=2):
    assert r.returncode == code, (r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr, r.stderr
    lines = [x for x in r.stderr.strip().splitlines() if not x.startswith("cosim: warning:")]
    assert len(lines) == 1, r.stderr
    return lines[0]


@pytest.mark.parametrize("orch,sets,says", [
    ("quarter_car_passive.json", "body.m=0", "body: m must be > 0 kg, got 0"),
    ("quarter_car_passive.json", "body.m=-5", "body.m (mass) is -5 kg, below its minimum 0 kg"),
    ("quarter_car_passive.json", "strut.network=S9", "network 'S9': element 'S9' must start with one of k"),
    ("restrained_wheelset.json", "contact.W=0", "contact: W must be > 0 N, got 0"),
    ("restrained_wheelset.json", "wheelset.m=0", "wheelset: m must be > 0 kg, got 0"),
])
def test_the_fmus_own_message_reaches_the_user(orch, sets, says, tmp_path, built_fmus):
    """The text a pythonfmu FMU raises went to the logger of the last instance created; it is now
    routed by the instance name the FMU passes, and named after that instance."""
    line = one_line_error(cosim_cli("run", ORCH / orch, "--set", sets, "-o", tmp_path / "x.mcap"))
    assert says in line and "no message from the FMU" not in line, line


@pytest.mark.parametrize("sets,says", [
    ("body.m=inf", "body.m (mass) must be a finite number, got inf"),
    ("tyre.k=0", "tyre: k must be > 0 N/m, got 0"),
    ("strut.k=-22000", "strut.k (element k) is -22000 N/m, below its minimum 0 N/m"),
    ("tyre.c=nan", "must be a finite number, got nan"),
])
def test_values_outside_their_range_are_refused(sets, says, tmp_path, built_fmus):
    """Parameters carry min/max in the modelDescription; cosim checks values before instantiating
    (strict bounds such as m > 0 the FMU checks at initialisation, with its message routed)."""
    line = one_line_error(cosim_cli("run", ORCH / "quarter_car_passive.json", "--set", sets,
                                    "-o", tmp_path / "x.mcap"))
    assert says in line, line


def test_ranges_are_in_the_model_description(built_fmus):
    from fmpy import read_model_description

    md = read_model_description(str(built_fmus["strut"]))
    k = next(v for v in md.modelVariables if v.name == "k")
    assert float(k.min) == 0.0
    md = read_model_description(str(built_fmus["mechatronic"]))
    alpha = next(v for v in md.modelVariables if v.name == "alpha")
    assert (float(alpha.min), float(alpha.max)) == (0.0, 1.0)


def test_a_batch_summary_carries_the_fmus_message(tmp_path, built_fmus):
    import pyarrow.parquet as pq

    shutil.copytree(ORCH / "tracks", tmp_path / "tracks")
    shutil.copy(ORCH / "quarter_car_passive.json", tmp_path / "qc.json")
    batch = tmp_path / "b.json"
    batch.write_text(json.dumps({"orchestration": "qc.json", "set": {"stop_time": 0.1},
                                 "cases": [{"name": "ok", "set": {}}, {"name": "massless", "set": {"body.m": 0.0}}],
                                 "metrics": [{"name": "rms", "fn": "rms", "signal": "body.top.z.a"}]}))
    r = cosim_cli("batch", batch, "-o", tmp_path / "out", "--no-progress", "-j", "1")
    assert r.returncode == 1, r.stderr
    rows = {x["case"]: x for x in pq.read_table(tmp_path / "out" / "summary.parquet").to_pylist()}
    assert rows["ok"]["status"] == "ok"
    assert "m must be > 0 kg" in rows["massless"]["error"], rows["massless"]["error"]
