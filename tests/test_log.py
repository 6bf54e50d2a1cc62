"""MCAP logs: every signal, decodable as ros2msg/CDR, attachments, metadata, crash safety, export, review."""
import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from conftest import ORCH, cosim_cli
from cosim.logs import IncompleteLogWarning, partial_path, read
from cosim.run import simulate


@pytest.fixture(scope="module")
def pi_log(tmp_path_factory, built_fmus):
    out = tmp_path_factory.mktemp("log") / "pi.mcap"
    simulate(ORCH / "quarter_car_parallel_inerter.json", output=out)
    return out


def test_every_variable_of_every_instance_is_logged(pi_log):
    from cosim import orchestration

    orch = orchestration.load(ORCH / "quarter_car_parallel_inerter.json")
    log = read(pi_log)
    for inst, info in orch.fmus.items():
        for name, v in info.variables.items():
            if v.causality in ("input", "output"):
                assert f"{inst}.{name}" in log, f"{inst}.{name} missing"
    assert len(log.time) == 5001 and np.allclose(np.diff(log.time), 1e-3)


def test_ros2_decoder_reads_the_same_numbers(pi_log):
    """The mcap project's ROS 2 decoder (what Foxglove implements) decodes our schema and CDR."""
    log = read(pi_log)
    with open(pi_log, "rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        decoded = [(d.time, d.body.top_z_a, d.strut.force) for _, _, _, d in r.iter_decoded_messages()]
    arr = np.array(decoded)
    assert np.array_equal(arr[:, 0], log.time)
    assert np.array_equal(arr[:, 1], log["body.top.z.a"])
    assert np.array_equal(arr[:, 2], log["strut.force"])


def test_attachments_and_metadata(pi_log):
    log = read(pi_log, attachments=True)
    names = set(log.attachments)
    assert "orchestration/quarter_car_parallel_inerter.json" in names
    assert "track/step_0p1m.csv" in names
    assert {n for n in names if n.startswith("fmu/")} and all(
        log.attachments[n].startswith(b"<?xml") for n in names if n.startswith("fmu/"))
    meta = log.metadata["cosim"]
    versions = json.loads(meta["versions"])
    assert {"cosim", "fmpy", "pythonfmu", "mcap", "numpy"} <= set(versions)
    fmus = json.loads(meta["fmus"])
    assert set(fmus) == {"body", "wheel", "strut", "tyre"} and all(v["guid"] for v in fmus.values())
    assert "seeds" in meta
    assert json.loads(meta["parameters"])["strut"]["b"] == 6.0


def test_export_csv_and_review_json(pi_log, tmp_path):
    csv = tmp_path / "pi.csv"
    r = cosim_cli("export", pi_log, "--csv", csv)
    assert r.returncode == 0, r.stderr
    header = csv.read_text().splitlines()[0].split(",")
    assert header[0] == "time" and "body.top.z.a" in header and "strut.force" in header
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    log = read(pi_log)
    assert np.allclose(data[:, header.index("body.top.z.a")], log["body.top.z.a"], rtol=1e-9, atol=1e-12)
    r = cosim_cli("review", pi_log, "--json")
    assert r.returncode == 0, r.stderr
    rows = {x["signal"]: x for x in json.loads(r.stdout)["signals"]}
    a = log["body.top.z.a"]
    assert rows["body.top.z.a"]["rms"] == pytest.approx(np.sqrt(np.mean(a ** 2)), rel=1e-12)
    assert rows["body.top.z.a"]["max"] == pytest.approx(a.max())
    r = cosim_cli("review", pi_log)
    assert "body.top.z.a" in r.stdout and "/cosim" in r.stdout


def test_export_time_range_and_signal_patterns(pi_log, tmp_path):
    csv = tmp_path / "part.csv"
    r = cosim_cli("export", pi_log, "--csv", csv, "--signals", "body.*", "--start", "1", "--end", "2")
    assert r.returncode == 0, r.stderr
    header = csv.read_text().splitlines()[0].split(",")
    assert all(h == "time" or h.startswith("body.") for h in header)
    t = np.loadtxt(csv, delimiter=",", skiprows=1)[:, 0]
    assert t[0] == pytest.approx(1.0) and t[-1] < 2.0


def test_decimation_and_log_selection(tmp_path, built_fmus):
    raw = json.loads((ORCH / "quarter_car_passive.json").read_text())
    raw["log"] = {"signals": ["body.*", "strut.force"], "decimation": 10}
    raw["track"]["file"] = str(ORCH / "tracks" / "step_0p1m.csv")
    p = tmp_path / "o.json"
    p.write_text(json.dumps(raw))
    res = simulate(p, output=tmp_path / "d.mcap")
    log = read(res.log_path)
    assert len(log.time) == 501
    assert all(n.startswith("body.") or n.startswith("master.coupling_energy.")
               or n in ("strut.force", "master.loop_residual", "master.iterations", "master.h",
                        "master.step_error") for n in log.signals)
    full = read(simulate(ORCH / "quarter_car_passive.json", output=tmp_path / "f.mcap").log_path)
    assert np.array_equal(log["body.top.z.a"], full["body.top.z.a"][::10])


def test_killed_run_leaves_a_readable_prefix(tmp_path, built_fmus):
    full_out, cut_out = tmp_path / "full.mcap", tmp_path / "cut.mcap"
    raw = json.loads((ORCH / "quarter_car_passive.json").read_text())
    raw["track"].update(file=str(ORCH / "tracks" / "step_0p1m.csv"), speed=1.0)  # a long run on the step
    orch = tmp_path / "long.json"
    orch.write_text(json.dumps(raw))
    r = cosim_cli("run", orch, "--stop-time", "20", "-o", full_out, "-q")
    assert r.returncode == 0, r.stderr
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "run", str(orch), "--stop-time", "400",
                             "-o", str(cut_out), "-q"])
    part = partial_path(cut_out)  # a log is written beside its target until it is closed
    deadline = time.time() + 60
    while time.time() < deadline and (not part.exists() or part.stat().st_size < 600_000):
        assert proc.poll() is None, "the run ended before it could be killed"
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not cut_out.exists()
    with pytest.warns(IncompleteLogWarning, match="the run was killed"):
        cut = read(part)
    assert not cut.complete
    assert cut.time.size > 1000
    full = read(full_out)
    n = min(cut.time.size, full.time.size)
    assert np.array_equal(cut.time[:n], full.time[:n])
    assert np.array_equal(cut["body.top.z.a"][:n], full["body.top.z.a"][:n])


def test_log_times_are_the_epoch_plus_simulated_time(tmp_path, built_fmus):
    """Foxglove shows a log's dates from its log times: the run's start (or --epoch) plus the simulated
    time; the message keeps the exact simulated time and cosim's readers give simulated time."""
    from cosim.logs.reader import time_span

    out = tmp_path / "e.mcap"
    r = cosim_cli("run", ORCH / "quarter_car_passive.json", "-o", out, "-q", "--stop-time", "1",
                  "--epoch", "2026-01-01T08:00:00Z")
    assert r.returncode == 0, r.stderr
    epoch = 1767254400 * 10 ** 9  # 2026-01-01 08:00:00 UTC
    with open(out, "rb") as f:
        msgs = [m for _, _, m in make_reader(f).iter_messages()]
    for m in msgs[::97]:
        t = float(np.frombuffer(m.data, "<f8", 1, 4)[0])
        assert m.log_time == epoch + round(t * 1e9) and m.publish_time == m.log_time
    d = read(out, t_range=(0.25, 0.5))
    assert d.time[0] == pytest.approx(0.25) and d.time[-1] == pytest.approx(0.499) and d.time.size == 250
    assert time_span(out)[:2] == pytest.approx((0.0, 1.0))
    before = time.time_ns()
    res = simulate(ORCH / "quarter_car_passive.json", output=tmp_path / "now.mcap", stop_time=0.1)
    with open(res.log_path, "rb") as f:
        first = next(iter(make_reader(f).iter_messages()))[2].log_time
    assert before <= first <= time.time_ns()
    bad = cosim_cli("run", ORCH / "quarter_car_passive.json", "--epoch", "yesterday")
    assert bad.returncode == 2 and "--epoch" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("epoch", ["1767225600000", "1960-01-01T00:00:00Z", "-5"])
def test_an_epoch_outside_what_a_log_can_hold_is_one_line(epoch, tmp_path):
    r = cosim_cli("run", ORCH / "quarter_car_passive.json", "--epoch", epoch, "-o", tmp_path / "x.mcap")
    assert r.returncode == 2 and "--epoch" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.mcap").exists()
