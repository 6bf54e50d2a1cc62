"""Issue 28: nothing overwritten by surprise, archives confined, resources bounded, no silent misses.
Each test reproduces a case of the issue's audit on the real command line."""
import json
import os
import signal
import subprocess
import sys
import time
import zipfile

import pytest
from mcap.writer import Writer

from conftest import ORCH, cosim_cli
from test_trust_cli import one_line

QUARTER = ORCH / "quarter_car_passive.json"




def _same(path, data: bytes):
    assert path.read_bytes() == data


def test_no_command_writes_onto_the_file_it_reads(log, tmp_path):
    """report/export/plot/layout/recover -o the log itself, through a symlink, a hard link or '..':
    refused in one line, the log byte-identical (report -o L.mcap exited 0 with the log now HTML)."""
    data = log.read_bytes()
    link, hard = tmp_path / "link.csv", tmp_path / "hard.csv"
    link.symlink_to(log)
    os.link(log, hard)
    dotted = log.parent / ".." / log.parent.name / log.name
    cases = [("report", log, "-o", log), ("export", log, "--csv", log), ("export", log, "--csv", link),
             ("export", log, "--csv", hard), ("export", log, "--parquet", dotted),
             ("plot", log, "--signals", "body.*", "-o", log), ("layout", log, "-o", log),
             ("recover", log, "-o", hard)]
    for args in cases:
        one_line(cosim_cli(*args), "write", "another file")
        _same(log, data)


def test_export_ssp_onto_its_orchestration_is_refused(tmp_path, built_fmus):
    orch = tmp_path / "q.json"
    raw = json.loads(QUARTER.read_text())
    raw["track"]["file"] = str(ORCH / raw["track"]["file"])
    orch.write_text(json.dumps(raw))
    before = orch.read_bytes()
    one_line(cosim_cli("export-ssp", orch, "-o", orch), "orchestration", "another file")
    assert orch.read_bytes() == before


def test_a_failed_export_leaves_the_old_file_whole(tmp_path, log):
    """Export of a damaged log over an existing CSV left an empty file: now it is written beside and
    renamed only when whole."""
    damaged = tmp_path / "damaged.mcap"
    data = bytearray(log.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 64] = b"\xff" * 64  # a chunk no longer matches its CRC
    damaged.write_bytes(bytes(data))
    csv = tmp_path / "old.csv"
    csv.write_text("precious\n")
    r = cosim_cli("export", damaged, "--csv", csv)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert csv.read_text() == "precious\n"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temp file left


def test_device_nodes_are_never_replaced(tmp_path, log):
    """-o /dev/null replaced the node with a regular file (as root, /dev/null itself)."""
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    one_line(cosim_cli("run", QUARTER, "--stop-time", "0.1", "-o", fifo, "-q"), "not a regular file")
    one_line(cosim_cli("export", log, "--csv", fifo), "not a regular file")
    one_line(cosim_cli("report", log, "-o", fifo), "not a regular file")
    assert fifo.is_fifo()


def test_an_interrupted_run_keeps_the_complete_log_it_would_replace(tmp_path, log):
    """SIGTERM to a run over a complete log replaced it with the incomplete one: now the incomplete
    log goes beside it and the run names both."""
    target = tmp_path / "L.mcap"
    target.write_bytes(log.read_bytes())
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "run", str(QUARTER), "--stop-time", "24",
                             "--step-size", "1e-4", "-o", str(target), "-q"], stderr=subprocess.PIPE, text=True)
    part = target.with_name("L.mcap.partial")
    for _ in range(600):
        if part.exists() and part.stat().st_size > 100_000:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    err = proc.stderr.read()
    assert proc.wait() == 143, err
    _same(target, log.read_bytes())
    kept = tmp_path / "L.incomplete.mcap"
    assert f"log: {kept}, marked incomplete; {target} was left as it was" in err
    from cosim.logs import read

    got = read(kept, warn=False)
    assert not got.complete and got.status.reason == "interrupted by SIGTERM"


def test_a_diverging_run_keeps_the_complete_log(tmp_path, log, built_fmus):
    target = tmp_path / "L.mcap"
    target.write_bytes(log.read_bytes())
    r = cosim_cli("run", ORCH / "one_wheel_train_A2.json", "--algorithm", "jacobi", "--step-size", "1e-4",
                  "-o", target)
    assert r.returncode == 3, r.stderr
    _same(target, log.read_bytes())
    assert (tmp_path / "L.incomplete.mcap").exists()


def _ssp(tmp_path, built_fmus, edit):
    """The quarter car's SSP with its SystemStructure.ssd edited by ``edit(text) -> text``."""
    ssp = tmp_path / "q.ssp"
    assert cosim_cli("export-ssp", QUARTER, "-o", ssp).returncode == 0
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(ssp) as a, zipfile.ZipFile(bad, "w") as b:
        for i in a.infolist():
            data = a.read(i.filename)
            if i.filename == "SystemStructure.ssd":
                data = edit(data.decode()).encode()
            b.writestr(i, data)
    return bad


def test_ssp_components_and_tracks_stay_inside_the_archive(tmp_path, built_fmus):
    """A source of ../../x.fmu or an absolute path ran an FMU from outside; a track file outside was read
    and attached to the log (a credentials file ended up in the MCAP)."""
    secret = tmp_path / "credentials.csv"
    secret.write_text("distance [m],z [m]\n0,0\n1,0\n")
    outside = next(iter(built_fmus.values()))
    for edit in (lambda s: s.replace('source="resources/mass.fmu"', f'source="{outside}"', 1),
                 lambda s: s.replace('source="resources/mass.fmu"', 'source="../../../../mass.fmu"', 1)):
        r = cosim_cli("run", _ssp(tmp_path, built_fmus, edit), "-o", tmp_path / "x.mcap", "-q")
        one_line(r, "source", "is not a file in the archive")
    track = _ssp(tmp_path, built_fmus, lambda s: s.replace('"file": "resources/tracks/step_0p1m.csv"',
                                                           f'"file": "{secret}"'))
    one_line(cosim_cli("run", track, "-o", tmp_path / "x.mcap", "-q"), "track", "is not a file in the archive")
    assert not (tmp_path / "x.mcap").exists()


def test_ssp_numbers_are_checked(tmp_path, built_fmus):
    bad = _ssp(tmp_path, built_fmus, lambda s: s.replace('stopTime="', 'stopTime="abc', 1))
    one_line(cosim_cli("run", bad, "-q", "-o", tmp_path / "x.mcap"), "stopTime", "finite number")


def test_a_track_error_does_not_echo_the_file(tmp_path):
    """A track of /etc/passwd printed its lines in the error."""
    secret = "root:x:0:0:root:/root:/bin/bash-and-much-more-private-text"
    track = tmp_path / "t.csv"
    track.write_text(f"{secret}\nalice:x:1000:1000::/home/alice:/bin/sh\n")
    raw = json.loads(QUARTER.read_text())
    raw["track"]["file"] = str(track)
    orch = tmp_path / "q.json"
    orch.write_text(json.dumps(raw))
    line = one_line(cosim_cli("run", orch, "-q", "-o", tmp_path / "x.mcap"), str(track))
    assert secret not in line and "alice" not in line


def test_a_zip_bomb_fmu_is_refused_and_leaves_nothing(tmp_path, built_fmus):
    """A 1.3 MB FMU with a deflated 1 GiB member was extracted (1.1 GB into the cache)."""
    src = built_fmus["mass"]
    bomb = tmp_path / "bomb.fmu"
    with zipfile.ZipFile(src) as a, zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as b:
        for i in a.infolist():
            b.writestr(i, a.read(i.filename))
        with b.open("resources/zeros.bin", "w") as f:
            for _ in range(16):
                f.write(b"\0" * (1 << 24))  # 256 MiB of zeros
    assert bomb.stat().st_size < 2e6
    raw = json.loads(QUARTER.read_text())
    raw["instances"]["body"]["fmu"] = str(bomb)
    raw["track"]["file"] = str(ORCH / raw["track"]["file"])
    orch = tmp_path / "q.json"
    orch.write_text(json.dumps(raw))
    cache = tmp_path / "cache"
    env = dict(os.environ, COSIM_EXTRACT_CACHE=str(cache))
    r = subprocess.run([sys.executable, "-m", "cosim", "run", str(orch), "-q", "-o", str(tmp_path / "x.mcap")],
                       capture_output=True, text=True, env=env)
    one_line(r, "zeros.bin", "zip bomb")
    assert sum(p.stat().st_size for p in cache.rglob("*") if p.is_file()) < 1e6


def test_an_unwritable_extract_cache_leaves_no_temp_folders(tmp_path, built_fmus):
    """Three ~800 KB folders were left in the temp directory per run (atexit never runs under os._exit)."""
    cache = tmp_path / "ro"
    cache.write_text("not a folder")  # the cache root cannot be made
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = dict(os.environ, COSIM_EXTRACT_CACHE=str(cache / "x"), TMPDIR=str(tmp))
    r = subprocess.run([sys.executable, "-m", "cosim", "run", str(QUARTER), "--stop-time", "0.1", "-q", "-o",
                        str(tmp_path / "x.mcap")], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    assert list(tmp.iterdir()) == []


@pytest.mark.parametrize("args, expected", [
    (["run", QUARTER, "--step-size", "1e-10"], ["5e+10 steps", "step_size"]),
    (["run", QUARTER, "--step-size", "1e-300"], ["steps", "larger step"]),
    (["track", "iso8608", "--duration", "1e9"], ["4e+11 points", "ISO 8608"]),
    (["track", "fra", "--length", "1e12"], ["points", "fra"]),
    (["track", "step", "--height", "nan"], ["--height", "finite"]),
])
def test_sizes_are_refused_before_allocating(tmp_path, args, expected, built_fmus):
    """--step-size 1e-10 asked for 373 GiB, 1e-300 was a traceback, a 1e9 s road asked for 1.46 TiB,
    --height nan wrote a NaN track."""
    one_line(cosim_cli(*args, "-o", tmp_path / "out"), *expected)
    assert not (tmp_path / "out").exists()


def _batch(tmp_path, grid, name="b.json", **extra):
    spec = {"orchestration": str(ORCH / "quarter_car_parallel_inerter.json"), "grid": grid,
            "metrics": [{"name": "rms", "fn": "rms", "signal": "body.top.z.a"}], **extra}
    path = tmp_path / name
    path.write_text(json.dumps(spec))
    return path


def test_a_huge_or_repeated_grid_is_refused_even_in_a_dry_run(tmp_path, built_fmus):
    """A grid of 1e12 points hung or died with MemoryError even with --dry-run; duplicate points ran the
    same key three times at once."""
    huge = _batch(tmp_path, {"strut.b": {"from": 0, "to": 1, "num": 1000000},
                             "strut.c": {"from": 0, "to": 1, "num": 1000000}})
    one_line(cosim_cli("batch", huge, "--dry-run"), "1e+12 runs")
    step = _batch(tmp_path, {"strut.b": {"from": 0, "to": 1e12, "step": 1}})
    one_line(cosim_cli("batch", step, "--dry-run"), "grid.strut.b", "runs is more than")
    dup = _batch(tmp_path, {"strut.b": [1.0, 2.0, 1.0]})
    one_line(cosim_cli("batch", dup, "--dry-run"), "grid.strut.b", "given twice")


def test_files_that_are_not_regular_or_nest_too_deep(tmp_path):
    """/dev/zero was read until memory ran out; JSON nested 100 000 deep was a traceback."""
    one_line(cosim_cli("run", "/dev/zero"), "not a regular file")
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100000 + "]" * 100000)
    one_line(cosim_cli("run", deep), "nested too deep")
    one_line(cosim_cli("batch", deep), "nested too deep")


def test_a_derived_expression_that_overflows(tmp_path, built_fmus):
    from cosim.errors import CosimError
    from cosim.studies import batch

    path = _batch(tmp_path, {"strut.b": [1.0]}, derived={"strut.c": "9 ** 9 ** 9 ** 9"})
    with pytest.raises(CosimError, match="overflows"):
        batch.load(path)
    path = _batch(tmp_path, {"strut.b": [1.0]}, derived={"strut.c": "-" * 9000 + "1"})
    with pytest.raises(CosimError, match="nested too deep|not an arithmetic"):
        batch.load(path)


def test_a_duplicate_instance_name_is_refused(tmp_path, built_fmus):
    """The last of two "body" instances silently won."""
    text = QUARTER.read_text().replace('"instances": {', '"instances": {"body": {"fmu": "mass"},', 1)
    orch = tmp_path / "q.json"
    orch.write_text(text)
    one_line(cosim_cli("run", orch), "'body' appears twice")


def test_patterns_that_match_nothing_name_close_matches(tmp_path, log, built_fmus):
    """log.signals ["bdy.*"] logged no FMU signal with exit 0; review --signals 'bdy.*' printed an empty table."""
    raw = json.loads(QUARTER.read_text())
    raw["log"] = {"signals": ["bdy.*"]}
    raw["track"]["file"] = str(ORCH / raw["track"]["file"])
    orch = tmp_path / "q.json"
    orch.write_text(json.dumps(raw))
    one_line(cosim_cli("run", orch, "-o", tmp_path / "x.mcap"), "log.signals", "'bdy.*' matches no signal",
             "body.*")
    one_line(cosim_cli("review", log, "--signals", "bdy.*"), "matches no signal", "body.*")


def test_an_mcap_from_another_program_is_not_a_cosim_log(tmp_path, log):
    """An MCAP with a /cosim topic from another program was KeyError: 'signals' in every reader."""
    foreign = tmp_path / "foreign.mcap"
    with open(foreign, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("x", "jsonschema", b"{}")
        cid = w.register_channel("/cosim", "json", sid)
        w.add_message(cid, log_time=0, data=b"{}", publish_time=0)
        w.finish()
    for args in (["review", foreign], ["export", foreign, "--csv", tmp_path / "f.csv"],
                 ["plot", foreign, "--signals", "x", "-o", tmp_path / "f.png"],
                 ["report", foreign, "-o", tmp_path / "f.html"], ["compare", foreign, log], ["metrics", foreign]):
        one_line(cosim_cli(*args), "not a cosim log")


def test_recover_refuses_a_log_a_live_run_is_writing(tmp_path, built_fmus):
    out = tmp_path / "live.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "run", str(QUARTER), "--stop-time", "24",
                             "--step-size", "1e-4", "-o", str(out), "-q"], stderr=subprocess.DEVNULL)
    part = tmp_path / "live.mcap.partial"
    try:
        for _ in range(600):
            if part.exists() and part.stat().st_size > 10_000:
                break
            time.sleep(0.05)
        one_line(cosim_cli("recover", part, "-o", tmp_path / "rec.mcap"), "a live run is writing")
        assert not (tmp_path / "rec.mcap").exists()
    finally:
        proc.terminate()
        proc.wait()


def test_a_closed_pipe_on_both_streams_exits_2_every_time(tmp_path, built_fmus):
    """`cosim run … 2>&1 | head` exited 1 half the time (a second BrokenPipeError)."""
    for _ in range(3):
        r, w = os.pipe()
        os.close(r)
        proc = subprocess.run([sys.executable, "-m", "cosim", "run", str(QUARTER), "--stop-time", "0.1",
                               "-o", str(tmp_path / "p.mcap")], stdout=w, stderr=w)
        os.close(w)
        assert proc.returncode == 2


def _procs_with(text: str) -> list[int]:
    """PIDs of live processes whose command line or environment mentions ``text`` (a batch's folder)."""
    found = []
    for d in os.listdir("/proc"):
        if not d.isdigit() or int(d) == os.getpid():
            continue
        try:
            with open(f"/proc/{d}/cmdline", "rb") as f:
                cmd = f.read().decode(errors="replace")
            with open(f"/proc/{d}/stat") as f:
                state = f.read().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if text in cmd and state != "Z":
            found.append(int(d))
    return found


def _start_batch(tmp_path, out, n=21, **extra):
    spec = _batch(tmp_path, {"strut.b": {"from": 0, "to": 10 * (n - 1), "step": 10}}, **extra)
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "batch", str(spec), "-o", str(out), "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    for _ in range(1200):
        if len(list(out.glob("runs/*/result.json"))) >= 2:
            break
        time.sleep(0.05)
    return spec, proc


def test_sigterm_to_a_batch_writes_what_finished_and_stops_its_workers(tmp_path, built_fmus):
    """SIGTERM exited 143 with no summary and orphaned the workers; a second batch on the same folder
    made both report runs failed that had finished."""
    import csv

    out = tmp_path / "out"
    spec, proc = _start_batch(tmp_path, out)
    second = cosim_cli("batch", spec, "-o", out, "--no-progress")
    one_line(second, "another batch", f"process {proc.pid}")
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "runs finished" in err and "summary.csv" in err
    rows = list(csv.DictReader(open(out / "summary.csv")))
    ok = {r["run"] for r in rows if r["status"] == "ok"}
    stored = {p.parent.name for p in out.glob("runs/*/result.json")
              if json.loads(p.read_text())["status"] == "ok"}
    assert ok == stored and len(ok) >= 2
    assert {r["status"] for r in rows} <= {"ok", "interrupted"} and len(rows) == 21
    time.sleep(0.5)
    assert _procs_with(str(spec)) == []


def test_a_sigkilled_batch_leaves_no_worker_and_resumes_at_once(tmp_path, built_fmus):
    """A SIGKILLed batch left its workers running under PID 1 holding a log's lock; resumed at once, the
    run failed ('another run is writing this log') while its result.json said ok."""
    import csv

    out = tmp_path / "out"
    spec, proc = _start_batch(tmp_path, out, n=4, set={"step_size": 2e-4})  # runs of several seconds
    proc.kill()
    proc.wait()
    for _ in range(20):  # well within a run: a worker that finished its run first would still be there
        if not _procs_with(str(spec)):
            break
        time.sleep(0.05)
    assert _procs_with(str(spec)) == []
    r = cosim_cli("batch", spec, "-o", out, "--no-progress")
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(open(out / "summary.csv")))
    assert [x["status"] for x in rows] == ["ok"] * 4


def test_a_killed_dask_worker_takes_its_run_process_with_it(tmp_path, built_fmus):
    """A Dask worker killed mid-run left its cosim.studies.worker child running under PID 1."""
    from distributed import Client, LocalCluster

    from cosim.studies import batch as batch_mod

    spec = _batch(tmp_path, {"strut.b": [1.0]}, set={"stop_time": 24, "step_size": 1e-4})
    b = batch_mod.load(spec)
    payload = b.runs[0].payload((tmp_path / "run").resolve(), b.metrics, b.metrics_key, b.log_signals)
    from cosim.studies.runners import run_isolated

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        fut = client.submit(run_isolated, payload, pure=False)
        part = tmp_path / "run" / "run.mcap.partial"
        for _ in range(1200):
            if part.exists() and part.stat().st_size > 10_000:
                break
            time.sleep(0.05)
        children = _procs_with("cosim.studies.worker")
        assert children
        (pid,) = [p for p in client.run(os.getpid).values()]
        os.kill(pid, signal.SIGKILL)
        for _ in range(100):
            if not set(children) & set(_procs_with("cosim.studies.worker")):
                break
            time.sleep(0.05)
        assert not set(children) & set(_procs_with("cosim.studies.worker"))
        fut.cancel()
