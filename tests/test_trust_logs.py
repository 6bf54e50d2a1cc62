"""No log is ever destroyed, and a log cut short is still read by standard tools (issue 15).

Each test reproduces one fault a new user met: a run that fails at load over a good log, an
output equal to an input, two runs on one log, SIGTERM / Ctrl-C, SIGKILL (then ``cosim recover``
and mcap's own ``make_reader``), a damaged chunk, an empty log under review."""
import json
import os
import random
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader

from conftest import ORCH, cosim_cli
from cosim.errors import CosimError
from cosim.logs import IncompleteLogWarning, partial_path, read
from cosim.logs.recover import recover
from cosim.logs.writer import McapLog


def _long_orchestration(tmp_path):
    """The passive quarter car on the step at walking speed: a run of any length."""
    raw = json.loads((ORCH / "quarter_car_passive.json").read_text())
    raw["track"].update(file=str(ORCH / "tracks" / "step_0p1m.csv"), speed=1.0)
    p = tmp_path / "long.json"
    p.write_text(json.dumps(raw))
    return p


def _start(orch, out, *extra):
    return subprocess.Popen([sys.executable, "-m", "cosim", "run", str(orch), "--stop-time", "400", "-o", str(out),
                             "-q", *extra], stderr=subprocess.PIPE, text=True)


def _wait_for_bytes(proc, path, n):
    deadline = time.time() + 60
    while time.time() < deadline and (not path.exists() or path.stat().st_size < n):
        assert proc.poll() is None, f"the run ended before it could be stopped: {proc.stderr.read()}"
        time.sleep(0.02)


def _sim_time(data: bytes) -> float:
    """The simulated time [s] a cosim message holds (after the 4-byte CDR header); its log time is
    the log's epoch plus it."""
    return float(np.frombuffer(data, "<f8", 1, 4)[0])


def _messages(path) -> list:
    with open(path, "rb") as f:
        return [(m.log_time, m.data) for _, _, m in make_reader(f).iter_messages()]


def test_run_failing_at_load_leaves_the_existing_log(tmp_path, built_fmus):
    out = tmp_path / "a.mcap"
    assert cosim_cli("run", ORCH / "quarter_car_passive.json", "-o", out, "--stop-time", "0.5", "-q").returncode == 0
    before = out.read_bytes()
    r = cosim_cli("run", ORCH / "quarter_car_passive.json", "-o", out, "--step-size", "5", "--stop-time", "1")
    assert r.returncode == 2 and "step_size: 5 s is longer than the run" in r.stderr, r.stderr
    assert out.read_bytes() == before and not partial_path(out).exists()
    # a run that stops at its first step (a diverging stiff spring) does not replace it either
    r = cosim_cli("run", ORCH / "quarter_car_passive.json", "-o", out, "--set", "strut.k=1e200",
                  "--algorithm", "gauss-seidel")
    assert r.returncode == 3 and f"{out} was left as it was" in r.stderr, r.stderr
    assert out.read_bytes() == before
    assert "Traceback" not in r.stderr


def test_output_equal_to_an_input_is_refused(tmp_path, built_fmus):
    orch = tmp_path / "car.json"
    raw = json.loads((ORCH / "quarter_car_passive.json").read_text())
    raw["track"]["file"] = str(ORCH / "tracks" / "step_0p1m.csv")
    orch.write_text(json.dumps(raw))
    text = orch.read_text()
    r = cosim_cli("run", orch, "-o", orch)
    assert r.returncode == 2 and "is the orchestration of this run" in r.stderr, r.stderr
    assert orch.read_text() == text
    track = tmp_path / "t.csv"
    track.write_bytes((ORCH / "tracks" / "step_0p1m.csv").read_bytes())
    raw["track"]["file"] = "t.csv"
    orch.write_text(json.dumps(raw))
    r = cosim_cli("run", orch, "-o", track)
    assert r.returncode == 2 and "is the track file of this run" in r.stderr, r.stderr
    assert track.read_bytes() == (ORCH / "tracks" / "step_0p1m.csv").read_bytes()


def test_second_run_on_a_log_being_written_is_refused(tmp_path, built_fmus):
    orch, out = _long_orchestration(tmp_path), tmp_path / "same.mcap"
    first = _start(orch, out)
    try:
        _wait_for_bytes(first, partial_path(out), 100_000)
        r = cosim_cli("run", orch, "-o", out, "--stop-time", "1", "-q")
        assert r.returncode == 2 and "another run is writing this log" in r.stderr, r.stderr
    finally:
        first.send_signal(signal.SIGTERM)
        first.wait(60)
    with pytest.warns(IncompleteLogWarning):
        log = read(out)
    assert np.all(np.diff(log.time) > 0)  # one run's messages, not two interleaved


@pytest.mark.parametrize("sig,code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_sigterm_and_sigint_finish_the_log_and_mark_it(tmp_path, built_fmus, sig, code):
    orch, out = _long_orchestration(tmp_path), tmp_path / "stopped.mcap"
    proc = _start(orch, out)
    _wait_for_bytes(proc, partial_path(out), 300_000)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    name = signal.Signals(sig).name
    assert proc.returncode == code and f"interrupted by {name} at t =" in err and "Traceback" not in err, err
    assert out.exists() and not partial_path(out).exists()
    msgs = _messages(out)  # a whole, indexed file: mcap's own reader reads it all
    with open(out, "rb") as f:
        status = {m.name: m.metadata for m in make_reader(f).iter_metadata()}["status"]
    assert status["complete"] == "false" and status["reason"] == f"interrupted by {name}"
    assert float(status["last_time"]) == pytest.approx(_sim_time(msgs[-1][1])) and 0 < float(status["last_time"]) < 400
    for cmd in (["review", out], ["export", out, "--csv", tmp_path / "x.csv"], ["compare", out, out],
                ["metrics", out]):
        r = cosim_cli(*cmd)
        assert r.returncode == 0 and f"incomplete log: interrupted by {name}" in r.stderr, (cmd, r.stderr)


def _whole_chunk_messages(path) -> list:
    """mcap's stream reader over the raw file up to where it breaks: the messages of whole chunks."""
    out = []
    with open(path, "rb") as f:
        try:
            for rec in StreamReader(f, skip_magic=False, validate_crcs=True).records:
                if type(rec).__name__ == "Message":
                    out.append((rec.log_time, rec.data))
        except Exception:  # noqa: BLE001 - the truncation point
            pass
    return out


def test_sigkill_then_recover_opens_in_make_reader_with_every_whole_chunk(tmp_path, built_fmus):
    orch, out = _long_orchestration(tmp_path), tmp_path / "killed.mcap"
    proc = _start(orch, out)
    _wait_for_bytes(proc, partial_path(out), random.Random().randint(300_000, 3_000_000))
    time.sleep(random.random() * 0.5)  # a random point of the run
    proc.send_signal(signal.SIGKILL)
    proc.wait(60)
    part = partial_path(out)
    assert not out.exists() and part.exists()
    expected = _whole_chunk_messages(part)
    assert len(expected) > 1000
    r = cosim_cli("recover", part, "-o", tmp_path / "fixed.mcap")
    assert r.returncode == 0, r.stderr
    got = _messages(tmp_path / "fixed.mcap")
    assert got == expected
    with pytest.warns(IncompleteLogWarning, match="recovered: the run was killed"):
        log = read(tmp_path / "fixed.mcap")
    assert log.time.size == len(expected) and log.status.last_time == pytest.approx(_sim_time(expected[-1][1]))
    # the next run on the same name says what to do with the killed run's file, and destroys nothing
    size = part.stat().st_size
    r = cosim_cli("run", orch, "-o", out, "--stop-time", "1")
    assert r.returncode == 2 and "cosim recover" in r.stderr and part.stat().st_size == size


def test_recover_keeps_every_whole_chunk_of_a_file_cut_anywhere(tmp_path, built_fmus):
    """The same property at 25 random cut points of one log (a killed writer at any byte)."""
    from cosim.run import simulate

    src = tmp_path / "whole.mcap"
    simulate(_long_orchestration(tmp_path), output=src, stop_time=40.0)
    data = src.read_bytes()
    rng = random.Random(15)
    for k in range(25):
        cut = tmp_path / f"cut{k}.mcap"
        cut.write_bytes(data[:rng.randint(2000, len(data) - 1)])
        fixed = tmp_path / f"fixed{k}.mcap"
        recover(cut, fixed)
        assert _messages(fixed) == _whole_chunk_messages(cut), k


def test_damaged_chunk_is_named_and_recover_keeps_the_others(tmp_path, built_fmus):
    from cosim.run import simulate

    src = tmp_path / "whole.mcap"
    simulate(_long_orchestration(tmp_path), output=src, stop_time=20.0)
    with open(src, "rb") as f:
        chunks = sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    bad = chunks[3]
    whole = _messages(src)
    raw = bytearray(src.read_bytes())
    raw[bad.chunk_start_offset + bad.chunk_length - 100] ^= 0xFF  # one flipped byte in its data
    src.write_bytes(bytes(raw))
    with pytest.raises(CosimError, match=f"the chunk at byte {bad.chunk_start_offset} is damaged"):
        read(src)
    r = cosim_cli("review", src)
    assert r.returncode == 2 and "is damaged" in r.stderr and "Traceback" not in r.stderr
    res = recover(src, tmp_path / "fixed.mcap")
    assert res.report.damaged == [bad.chunk_start_offset] and res.report.truncated_at is None
    in_bad = [bad.message_start_time <= t <= bad.message_end_time for t, _ in whole]
    assert any(in_bad)
    assert _messages(tmp_path / "fixed.mcap") == [m for m, lost in zip(whole, in_bad) if not lost]


def test_disk_full_is_one_line_and_keeps_what_was_written(tmp_path, built_fmus):
    tiny = tmp_path / "tiny"
    tiny.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(tiny)],
                             capture_output=True).returncode == 0
    if not mounted:
        pytest.skip("no tmpfs mount here (needs root): the full disk is not simulated")
    try:
        out = tiny / "full.mcap"
        r = cosim_cli("run", ORCH / "quarter_car_passive.json", "-o", out)
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
        line = r.stderr.strip().splitlines()[-1]
        # a log that could fit compressed 4:1 starts; the disk fills, or its last 5 % is left free
        assert ("no space left" in line.lower() or "is left on its disk" in line) and str(out) in line, line
        assert not out.exists() and partial_path(out).stat().st_size > 0
    finally:
        subprocess.run(["umount", str(tiny)])


def test_unwritable_folder_and_folder_as_output_are_one_line(tmp_path, built_fmus):
    r = cosim_cli("run", ORCH / "quarter_car_passive.json", "-o", tmp_path)
    assert r.returncode == 2 and "is a folder" in r.stderr and "Traceback" not in r.stderr, r.stderr
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if os.access(locked, os.W_OK):  # root ignores permissions: a file where a folder must go instead
            blocker = tmp_path / "file"
            blocker.write_text("x")
            target = blocker / "a.mcap"
        else:
            target = locked / "a.mcap"
        r = cosim_cli("run", ORCH / "quarter_car_passive.json", "-o", target)
        assert r.returncode == 2 and "cannot write the log" in r.stderr and "Traceback" not in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1
    finally:
        locked.chmod(0o700)


def test_review_of_an_empty_log_does_not_crash(tmp_path):
    out = tmp_path / "empty.mcap"
    log = McapLog(out, {"body": ["x"]}, {}, {})
    log.close()
    r = cosim_cli("review", out)
    assert r.returncode == 0 and "0 messages" in r.stderr + r.stdout and "Traceback" not in r.stderr, r.stderr


def test_a_log_is_written_beside_its_target_and_renamed_when_closed(tmp_path):
    out = tmp_path / "a.mcap"
    out.write_bytes(b"the user's earlier log")
    log = McapLog(out, {"body": ["x"]}, {}, {})
    log.write(0.0, np.array([1.0]))
    assert out.read_bytes() == b"the user's earlier log" and partial_path(out).exists()
    log.close()
    assert not partial_path(out).exists() and read(out)["body.x"].tolist() == [1.0]
