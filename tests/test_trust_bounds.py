"""Issue 28, second pass: every number a user gives is bounded before it is used, every file a
command names is refused as its output, and no error quotes more than identifies the value.
Each case is the real command line on real FMUs and logs."""
import json
import os
import struct
import zipfile

import numpy as np
import pytest

from conftest import ORCH, cosim_cli
from test_trust_cli import one_line

QUARTER = ORCH / "quarter_car_passive.json"




def _orch(tmp_path, name="o.json", **change):
    """The passive quarter car with ``change`` applied at the top level, in ``tmp_path``."""
    raw = json.loads(QUARTER.read_text())
    raw["track"]["file"] = str(ORCH / raw["track"]["file"])
    raw.update(change)
    path = tmp_path / name
    path.write_text(json.dumps(raw))
    return path


@pytest.mark.parametrize("args, expected", [
    (["--tolerance", "1e-300"], ["step.tolerance", "from 1e-10 to 1"]),
    (["--tolerance", "5"], ["step.tolerance", "from 1e-10 to 1"]),
    (["--max-step", "1e-300"], ["step.max", "at least 1e-09 s"]),
    (["--tolerance", "1e-3", "--step-size", "1e-300"], ["step.initial", "at least 1e-09 s"]),
    (["--max-step", "1e-9", "--stop-time", "20"], ["step.max", "2e+10 steps", "at most 1e-09 s"]),
])
def test_a_run_by_tolerance_is_bounded_before_it_starts(tmp_path, args, expected, built_fmus):
    """step.min/max 1e-300 were a ZeroDivisionError deep in the error estimate; a tolerance of 1e-300
    would have rejected every step."""
    one_line(cosim_cli("run", QUARTER, *args, "-o", tmp_path / "x.mcap"), *expected)
    assert not (tmp_path / "x.mcap").exists()


def test_export_ssp_refuses_a_step_no_run_could_take(tmp_path, built_fmus):
    one_line(cosim_cli("export-ssp", QUARTER, "--step-size", "1e-300", "-o", tmp_path / "a.ssp"),
             "step_size", "5e+300 steps")
    assert not (tmp_path / "a.ssp").exists()


@pytest.mark.parametrize("text, expected", [
    ('{"stop_time": NaN}', "NaN is not a JSON number"),
    ('{"stop_time": Infinity}', "Infinity is not a JSON number"),
    ('{"stop_time": 1e500}', "1e500 is beyond the range of a double"),
    ('{"stop_time": 1' + "0" * 5000 + "}", "4300 digits"),
])
def test_json_numbers_that_are_not_finite_doubles(tmp_path, text, expected):
    """Python's json reads NaN, Infinity and 1e500 (as inf) though JSON has none of them; a track speed
    of Infinity was accepted and a 5000-digit integer was a traceback."""
    path = tmp_path / "o.json"
    path.write_text(text)
    for cmd in (("run", path), ("batch", path, "--dry-run"), ("vehicle", "train", "--design", path, "-o",
                                                                tmp_path / "v.json")):
        one_line(cosim_cli(*cmd), str(path), expected)


@pytest.mark.parametrize("function, expected", [
    (" ".join(["1"] * 30) + " / 1 2", "30 coefficients: expected at most 21"),
    ("1e308 1e308 / 1e-308 1", "finite coefficients"),  # was an IndexError
    ("nan 1 / 1 1", "finite coefficients"),
    ("1 2 / abc", "expected numbers"),
])
def test_synthesize_bounds_the_function(function, expected):
    line = one_line(cosim_cli("synthesize", function), "synthesize Y(s) = ", expected)
    assert len(line) < 200, line


def test_design_lq_without_a_finite_solution(tmp_path, built_fmus):
    raw = json.loads((ORCH / "quarter_car_active.json").read_text())
    raw["instances"]["body"]["parameters"]["m"] = 1e-300
    path = tmp_path / "a.json"
    path.write_text(json.dumps(raw))
    one_line(cosim_cli("design", "lq", path, "-o", tmp_path / "d.json"), str(path), "no finite lq gains")
    one_line(cosim_cli("design", "lq", ORCH / "quarter_car_active.json", "--tyre-weight", "1e13", "-o",
                       tmp_path / "d.json"), "--tyre-weight", "at most 1e+12")
    assert not (tmp_path / "d.json").exists()


def test_review_tools_refuse_what_the_log_cannot_give(tmp_path, log):
    one_line(cosim_cli("modes", log, "--signals", "body.*", "--start", "1e308"), "--start", "0 logged points",
             "0–0.3 s")
    one_line(cosim_cli("metrics", log, "--metrics", "h2_step:body.top.z.a@step=nan"), "@step", "finite")
    one_line(cosim_cli("review", log, "--j1", "nope"), "--j1 'nope'", "body.top.z.a")
    assert "J1" in cosim_cli("review", log, "--j1", "wheel.top.z.a").stdout
    out = tmp_path / "e.x"
    one_line(cosim_cli("export", log, "--csv", out, "--parquet", out), "--csv and --parquet")
    one_line(cosim_cli("export", log, "--csv", out, "--start", "0.2", "--end", "0.1"), "--end 0.1")
    assert not out.exists()


def test_a_fifo_as_the_log_is_one_line(tmp_path):
    fifo = tmp_path / "L.mcap"
    os.mkfifo(fifo)
    for cmd in ("review", "recover"):
        one_line(cosim_cli(cmd, fifo, "-o", tmp_path / "r.mcap") if cmd == "recover" else cosim_cli(cmd, fifo),
                 "not a regular file")


def test_a_chunk_declaring_a_terabyte_is_damaged_not_inflated(tmp_path, log):
    """A chunk's uncompressed_size was trusted: 1 TiB declared, 1 TiB asked for."""
    data = bytearray(log.read_bytes())
    pos = 8  # the magic; then records: opcode, u64 length, content
    while data[pos] != 0x06:
        pos += 9 + struct.unpack_from("<Q", data, pos + 1)[0]
    struct.pack_into("<Q", data, pos + 9 + 16, 2 ** 40)  # after message start and end time
    bomb = tmp_path / "bomb.mcap"
    bomb.write_bytes(data)
    one_line(cosim_cli("review", bomb), f"the chunk at byte {pos} is damaged", "cosim recover")
    r = cosim_cli("recover", bomb, "-o", tmp_path / "fixed.mcap")
    assert r.returncode == 0 and (tmp_path / "fixed.mcap").exists(), r.stderr


def test_an_ssp_whose_xml_inflates_past_the_limit(tmp_path):
    path = tmp_path / "bomb.ssp"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", b" " * (65 * 2 ** 20))
    one_line(cosim_cli("run", path), "SystemStructure.ssd", "MiB")


def test_an_ssp_annotation_key_cosim_does_not_know(tmp_path, built_fmus):
    ssp = tmp_path / "q.ssp"
    assert cosim_cli("export-ssp", _orch(tmp_path), "-o", ssp).returncode == 0
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.infolist():
            body = src.read(item)
            if item.filename == "SystemStructure.ssd":
                body = body.replace(b'"step_size"', b'"stepsize"')
            dst.writestr(item, body)
    one_line(cosim_cli("run", bad), "annotation", "'stepsize'", "expected one of")


def test_a_run_by_tolerance_survives_export_ssp(tmp_path, built_fmus):
    """The SSP lost the orchestration's step object: exported, a run by tolerance came back fixed-step."""
    orch = tmp_path / "t.json"
    raw = json.loads((ORCH / "quarter_car_by_tolerance.json").read_text())
    raw["track"]["file"] = str(ORCH / raw["track"]["file"])
    raw["stop_time"] = 0.5
    orch.write_text(json.dumps(raw))
    ssp = tmp_path / "t.ssp"
    assert cosim_cli("export-ssp", orch, "-o", ssp).returncode == 0
    summaries = [json.loads(cosim_cli("run", src, "-o", tmp_path / f"{i}.mcap", "--json", "-q").stdout)
                 for i, src in enumerate((orch, ssp))]
    assert summaries[0]["steps"] == summaries[1]["steps"]
    assert summaries[1]["step_control"]["tolerance"] == raw["step"]["tolerance"]


def test_outputs_that_are_inputs_named_another_way(tmp_path, built_fmus):
    """vehicle -o onto its --track file; batch -o the folder of the batch file (its batch.json copy
    would replace it); batch -o a file."""
    (tmp_path / "t.csv").write_text("keep")
    one_line(cosim_cli("vehicle", "train", "--track", "t.csv", "-o", tmp_path / "t.csv"), "--track file")
    assert (tmp_path / "t.csv").read_text() == "keep"
    spec = {"orchestration": str(ORCH / "quarter_car_parallel_inerter.json"), "grid": {"strut.b": [1.0]},
            "metrics": [{"name": "rms", "fn": "rms", "signal": "body.top.z.a"}]}
    batch = tmp_path / "batch.json"
    batch.write_text(json.dumps(spec))
    before = batch.read_bytes()
    one_line(cosim_cli("batch", batch, "-o", tmp_path), "not the batch.json and runs of a batch")
    assert batch.read_bytes() == before
    (tmp_path / "runs").mkdir()  # now it looks like a batch's folder: the input rule still refuses it
    one_line(cosim_cli("batch", batch, "-o", tmp_path), "batch file read", "another output folder")
    assert batch.read_bytes() == before
    one_line(cosim_cli("batch", batch, "-o", tmp_path / "t.csv"), "is a file", "output folder")


def test_errors_quote_a_long_value_clipped(tmp_path, built_fmus):
    """A 1000-character stop_time, algorithm or network was quoted whole in the error."""
    raw = json.loads(QUARTER.read_text())
    cases = [({"stop_time": "x" * 1000}, "stop_time: expected number"),
             ({"algorithm": "y" * 1000}, "algorithm.name"),
             ({"z" * 500: 1}, "unknown key(s)")]
    for change, expected in cases:
        line = one_line(cosim_cli("run", _orch(tmp_path, **change)), expected)
        assert len(line) < 300, line
    raw["instances"]["strut"]["parameters"]["network"] = "k||" * 400
    inst = raw["instances"]
    line = one_line(cosim_cli("run", _orch(tmp_path, instances=inst)), "instances.strut.parameters.network",
                    "expected at most 400")
    assert len(line) < 300, line
    inst["strut"]["parameters"]["network"] = "k + (c"
    one_line(cosim_cli("run", _orch(tmp_path, instances=inst)), "instances.strut.parameters.network",
             "missing ')'")


def test_a_range_mistake_is_told_from_the_range(tmp_path, built_fmus):
    """grid step 0 said 'expected array' (the other branch of the grid's oneOf)."""
    spec = {"orchestration": str(ORCH / "quarter_car_parallel_inerter.json"),
            "grid": {"strut.b": {"from": 0, "to": 10, "step": 0}},
            "metrics": [{"name": "rms", "fn": "rms", "signal": "body.top.z.a"}]}
    path = tmp_path / "b.json"
    path.write_text(json.dumps(spec))
    one_line(cosim_cli("batch", path, "--dry-run"), "grid.strut.b.step", "expected a number > 0, got 0")


def test_track_sample_spacing_and_a_kink_off_the_track(tmp_path):
    out = tmp_path / "t.csv"
    r = cosim_cli("track", "sine", "--ds", "0.5", "--length", "100", "-o", out)
    assert r.returncode == 0 and "201 rows" in r.stdout, r.stdout + r.stderr  # 100 m / 0.5 m + 1
    one_line(cosim_cli("track", "step", "--ds", "1", "-o", out), "step", "no sample spacing")
    one_line(cosim_cli("track", "kink", "--at", "200", "--span", "600", "--length", "400", "-o", out),
             "kink", "0–400 m")


# -- a second audit's cases (330 tried; these failed) ---------------------------------------------

def _study(tmp_path, name, orch, **spec):
    """A batch or optimisation file ``name`` over the orchestration file ``orch``."""
    spec = {"orchestration": str(orch), "set": {"stop_time": 0.2},
            "metrics": [{"name": "rms", "fn": "rms", "signal": "body.top.z.a"}], **spec}
    if "objective" in spec:  # an optimisation: its metrics are its objective and constraints
        del spec["metrics"]
    path = tmp_path / name
    path.write_text(json.dumps(spec))
    return path


def _copy_orch(path):
    raw = json.loads((ORCH / "quarter_car_parallel_inerter.json").read_text())
    raw["track"]["file"] = str(ORCH / raw["track"]["file"])
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(raw))
    return path


def test_a_study_never_writes_onto_a_file_it_reads(tmp_path, built_fmus):
    """optimize --output onto its base orchestration replaced it (after every run); a batch whose
    orchestration was OUT/summary.csv replaced it with the summary; -o a folder of other files wrote
    into it."""
    base = _copy_orch(tmp_path / "qps.json")
    before = base.read_bytes()
    opt = _study(tmp_path, "op.json", base, parameters={"strut.b": [0, 20]},
                 objective={"name": "rms", "fn": "rms", "signal": "body.top.z.a"},
                 optimizer={"maxiter": 1, "popsize": 1})
    one_line(cosim_cli("optimize", opt, "-o", tmp_path / "o", "-j", "1", "--output", base),
             "--output", "base orchestration")
    assert base.read_bytes() == before and not (tmp_path / "o" / "runs").exists()
    folder = tmp_path / "dirX"
    orch = _copy_orch(folder / "summary.csv")
    (folder / "batch.json").write_text("{}")  # a batch's folder, so only the input rule can refuse it
    (folder / "runs").mkdir()
    batch = _study(tmp_path, "b.json", orch, grid={"strut.b": [1.0]})
    one_line(cosim_cli("batch", batch, "-o", folder), "summary.csv", "base orchestration")
    assert json.loads(orch.read_text())["instances"]
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "summary.csv").write_text("mine")
    one_line(cosim_cli("batch", _study(tmp_path, "b2.json", base, grid={"strut.b": [1.0]}), "-o", foreign),
             "not the batch.json and runs of a batch")
    assert (foreign / "summary.csv").read_text() == "mine"


def test_identify_never_plots_onto_its_log(tmp_path, log):
    rig = tmp_path / "riglog.png"
    rig.write_bytes(log.read_bytes())
    one_line(cosim_cli("identify", rig, "--plot", rig), "--plot", "the log read")
    assert rig.read_bytes() == log.read_bytes()
    one_line(cosim_cli("identify", log, "--plot", tmp_path / "x.mcap"), ".png or .svg")


def test_study_sizes_and_values_are_bounded(tmp_path, built_fmus):
    base = _copy_orch(tmp_path / "qps.json")
    huge = _study(tmp_path, "op.json", base, parameters={"strut.b": [0, 20]},
                  objective={"name": "rms", "fn": "rms", "signal": "body.top.z.a"},
                  optimizer={"maxiter": 10000, "popsize": 1000})
    one_line(cosim_cli("optimize", huge, "-o", tmp_path / "o"), "1e+07 runs", "popsize")  # was 24 GB
    cases = [({"grid": {"strut.c": [1000, 1e3]}}, "given twice"),
             ({"cases": [{"name": "a", "set": {}}, {"name": "a", "set": {"strut.b": 2}}]}, "cases[1].name"),
             ({"grid": {"strut.b": [1.0]}, "metrics": [{"name": "r", "fn": "rms", "signal": "body.top.z.a",
                                                          "window": [5, 1]}]}, "must come before the end"),
             ({"grid": {"strut.b": [1.0]}, "metrics": [{"name": "r", "fn": "rms", "signal": "body.top.z.a",
                                                          "window": [100, None]}]}, "stop time 0.2 s"),
             ({"sample": {"n": 1e9, "bounds": {"strut.b": [0, 10]}}}, "1e+09 runs")]
    for spec, expected in cases:
        one_line(cosim_cli("batch", _study(tmp_path, "b.json", base, **spec), "--dry-run"), expected)


def test_a_batch_reruns_a_result_it_did_not_write_whole(tmp_path, built_fmus):
    """A result.json without its 'error' key was a KeyError on resume."""
    batch = _study(tmp_path, "b.json", _copy_orch(tmp_path / "qps.json"), grid={"strut.b": [1.0]})
    out = tmp_path / "out"
    assert cosim_cli("batch", batch, "-o", out, "--no-progress").returncode == 0
    result = next((out / "runs").glob("*/result.json"))
    result.write_text(json.dumps({"status": "ok", "metrics": {"rms": 1.0}}))
    r = cosim_cli("batch", batch, "-o", out, "--no-progress")
    assert r.returncode == 0 and "0 already finished" in r.stdout, r.stdout + r.stderr
    assert json.loads(result.read_text())["metrics"]["rms"] != 1.0


@pytest.mark.parametrize("args, expected", [
    (["iso8608", "--waviness", "1e300"], "--waviness"),  # wrote an all-NaN track
    (["iso8608", "--n-min", "3", "--n-max", "1"], "below --n-max"),  # wrote an all-zero track
    (["iso8608", "--length", "10", "--n-min", "2.81", "--n-max", "2.83"], "no frequency"),
    (["iso8608", "--seed", "-1"], "--seed"),  # a numpy traceback
])
def test_road_generator_arguments(tmp_path, args, expected):
    one_line(cosim_cli("track", *args, "-o", tmp_path / "t.csv"), expected)
    assert not (tmp_path / "t.csv").exists()


def test_times_beyond_the_logs_clock_are_refused_up_front(tmp_path, built_fmus):
    """start_time 1e15 s overflowed the 64-bit nanosecond stamps: a traceback and a stale .partial."""
    raw = json.loads(QUARTER.read_text())
    raw.pop("track")
    raw.update(start_time=1e15, stop_time=1e15 + 0.5)
    path = tmp_path / "o.json"
    path.write_text(json.dumps(raw))
    one_line(cosim_cli("run", path, "-o", tmp_path / "x.mcap"), "start_time", "1e+09")
    assert list(tmp_path.iterdir()) == [path]


def test_metric_parameters_and_modes_of_a_constant_signal(log):
    for spec, expected in (("settling_time:body.top.z.x@final=abc", "@final"),  # UFuncNoLoopError
                           ("dynamic_tyre_load:tyre.load@static=abc", "@static"),
                           ("rms:body.top.z.a@zz=1", "no parameter 'zz'"),  # was ignored
                           ("sperling_wz:body.top.z.a@direction=up", "vertical, lateral")):
        one_line(cosim_cli("metrics", log, "--metrics", spec), expected)
    one_line(cosim_cli("modes", log, "--signals", "body.bottom.z.K"), "do not move")  # a LinAlgError


def _cosim_like(path, names, sizes, metadata=None, attachments=None, data=None):
    """An MCAP with a /cosim channel declaring ``names`` and messages of ``sizes`` bytes (``data``: of
    each message instead), ``metadata`` records and ``attachments``."""
    from mcap.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("cosim", "ros2msg", b"")
        cid = w.register_channel("/cosim", "cdr", sid, metadata={"signals": json.dumps(names)})
        for name, blob in (attachments or {}).items():
            w.add_attachment(0, 0, name, "application/octet-stream", blob)
        for name, record in (metadata or {}).items():
            w.add_metadata(name, record)
        for i, n in enumerate(sizes):
            w.add_message(cid, log_time=i * 1000, data=data(i) if data else bytes(n), publish_time=i * 1000)
        w.finish()
    return path


def test_a_crafted_cosim_channel_is_not_a_cosim_log(tmp_path):
    short = _cosim_like(tmp_path / "short.mcap", ["a", "b"], [28, 20, 28])  # 4 + 8 · 3 = 28
    twice = _cosim_like(tmp_path / "twice.mcap", ["a", "a"], [28, 28])
    for cmd in ("review", "export"):
        extra = ("--csv", tmp_path / "x.csv") if cmd == "export" else ()
        one_line(cosim_cli(cmd, short, *extra), "not a cosim log", "20 bytes")
        one_line(cosim_cli(cmd, twice, *extra), "not a cosim log", "'a' twice")


def test_compare_says_when_it_cuts_a_run(tmp_path, log, built_fmus):
    short = tmp_path / "short.mcap"
    assert cosim_cli("run", QUARTER, "--stop-time", "0.1", "-o", short, "-q").returncode == 0
    r = cosim_cli("compare", log, short, "--signals", "body.top.z.a")
    assert r.returncode == 0 and "common time span 0–0.1 s" in r.stderr and "runs 0–0.3 s" in r.stderr, r.stderr


def test_a_partial_file_that_is_a_link_is_never_written(tmp_path, built_fmus):
    target = tmp_path / "empty.json"
    target.write_text("")
    (tmp_path / "x.mcap.partial").symlink_to(target)
    one_line(cosim_cli("run", QUARTER, "--stop-time", "0.05", "-o", tmp_path / "x.mcap"), "symbolic link")
    assert target.read_text() == "" and not (tmp_path / "x.mcap").exists()


def test_a_disturbance_is_checked_as_the_flag(tmp_path, built_fmus):
    one_line(cosim_cli("critical-speed", ORCH / "restrained_wheelset.json", "--disturb", "nobody.x=1",
                       "--workers", "1"), "--disturb 'nobody.x=1'", "no instance 'nobody'")


def test_extraction_is_confined_by_path_not_by_prefix(tmp_path):
    from cosim.errors import CosimError
    from cosim.fmi.extract import safe_extract

    dest = tmp_path / "dest"
    archive = tmp_path / "a.fmu"
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr(f"../{dest.name}X/f", "outside")  # shares dest's name as a prefix
    with pytest.raises(CosimError, match="outside the extraction folder"):
        safe_extract(archive, dest)
    assert not (tmp_path / f"{dest.name}X").exists()


def test_help_shows_only_real_defaults():
    text = cosim_cli("run", "--help").stdout
    assert "(default: None)" not in text and "(default: True)" not in text and "(default: False)" not in text


# -- a third audit's cases (300 tried; these failed) ----------------------------------------------

def test_a_studys_own_files_are_never_written_through_a_link(tmp_path, built_fmus):
    """A planted progress.jsonl or .summary.csv.tmp link made the study write outside its folder."""
    base = _copy_orch(tmp_path / "qps.json")
    victim = tmp_path / "victim.txt"
    victim.write_text("keep")
    opt = _study(tmp_path, "op.json", base, parameters={"strut.b": [0, 20]},
                 objective={"name": "rms", "fn": "rms", "signal": "body.top.z.a"},
                 optimizer={"maxiter": 1, "popsize": 1})
    out = tmp_path / "o"
    (out / "runs").mkdir(parents=True)
    (out / "progress.jsonl").symlink_to(victim)
    one_line(cosim_cli("optimize", opt, "-o", out, "-j", "1"), "progress.jsonl", "symbolic link")
    from cosim.files import write_text

    target = tmp_path / "summary.csv"  # every file a study writes whole goes through files.writing
    (tmp_path / f".summary.csv.{os.getpid()}.tmp").symlink_to(victim)  # its temporary name, planted
    write_text(target, "a,b\n")
    assert victim.read_text() == "keep" and target.read_text() == "a,b\n" and not target.is_symlink()


def test_a_folder_of_other_files_is_not_an_optimisations(tmp_path, built_fmus):
    base = _copy_orch(tmp_path / "qps.json")
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "best.json").write_text("my design")
    (mine / "progress.jsonl").write_text("my notes")
    opt = _study(tmp_path, "op.json", base, parameters={"strut.b": [0, 20]},
                 objective={"name": "rms", "fn": "rms", "signal": "body.top.z.a"},
                 optimizer={"maxiter": 1, "popsize": 1})
    one_line(cosim_cli("optimize", opt, "-o", mine, "-j", "1"), "not the progress.jsonl and runs")
    assert (mine / "best.json").read_text() == "my design"
    for bad, expected in (({"mutation": 5}, "optimizer.mutation"), ({"init": "bogus"}, "optimizer.init"),
                          ({"recombination": -1}, "optimizer.recombination")):
        spec = json.loads(opt.read_text())
        spec["optimizer"].update(bad)
        opt.write_text(json.dumps(spec))
        one_line(cosim_cli("optimize", opt, "-o", tmp_path / "o2", "-j", "1"), expected)
        spec["optimizer"] = {"maxiter": 1, "popsize": 1}
        opt.write_text(json.dumps(spec))


def test_identify_never_replaces_a_file_by_default(tmp_path, built_fmus):
    """identify without --plot wrote LOG_bode.png over whatever was there."""
    rig = tmp_path / "rig.mcap"
    r = cosim_cli("run", ORCH / "rig_ballscrew_strut.json", "--stop-time", "2", "-o", rig, "-q")
    assert r.returncode == 0, r.stderr
    mine = tmp_path / "rig_bode.png"
    mine.write_text("my picture")
    r = cosim_cli("identify", rig)
    assert r.returncode == 0, r.stderr
    assert mine.read_text() == "my picture" and (tmp_path / "rig_bode-2.png").stat().st_size > 1000
    assert "rig_bode-2.png" in r.stdout


@pytest.mark.parametrize("args, expected", [
    (["track", "fra", "--length", "0.01"], "fewer than two spacings"),  # an FFT traceback
    (["track", "sine", "--wavelength", "1e300"], "fewer than two spacings"),  # a 1-row track
    (["track", "step", "--at", "1e308"], "--at"),  # a flat track
    (["track", "sine", "--speed", "20", "--duration", "100"], "--duration"),  # ignored
    (["synthesize", "1 2 / 1 1", "-o", "syn.json"], "--into"),  # -o ignored
])
def test_generator_and_synthesis_arguments(tmp_path, args, expected):
    if "-o" not in args:
        args = [*args, "-o", str(tmp_path / "t.csv")]
    one_line(cosim_cli(*args), expected)


def test_review_windows_and_segments(tmp_path, log):
    for cmd in (("plot", log, "--signals", "body.top.z.a", "-o", tmp_path / "p.png", "--start", "1e308"),
                ("export", log, "--csv", tmp_path / "e.csv", "--start", "5"),
                ("plot", log, "--signals", "body.top.z.a", "-o", tmp_path / "p.png", "--start", "0.2",
                 "--end", "0.1")):
        one_line(cosim_cli(*cmd), "--")  # an OverflowError, an empty CSV and an empty plot
    assert not (tmp_path / "p.png").exists() and not (tmp_path / "e.csv").exists()
    one_line(cosim_cli("metrics", log, "--metrics", "n_mv:body.top.z.a,-,-@window=1e308"), "@window")
    one_line(cosim_cli("report", log, "--signals", "nosuch", "-o", tmp_path / "r.html"), "--signals 'nosuch'")


def test_a_report_leaves_out_a_default_metric_that_does_not_apply(tmp_path, built_fmus):
    coarse = tmp_path / "coarse.mcap"
    assert cosim_cli("run", QUARTER, "--step-size", "0.01", "--stop-time", "1", "-o", coarse, "-q").returncode == 0
    r = cosim_cli("report", coarse, "-o", tmp_path / "r.html")
    assert r.returncode == 0 and "default metric left out" in r.stderr and "Nyquist" in r.stderr, r.stderr
    assert "J1" in (tmp_path / "r.html").read_text() or "j1" in (tmp_path / "r.html").read_text()


def test_a_log_cut_before_its_first_chunk_points_to_recover(tmp_path, log):
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(log.read_bytes()[:4000])
    one_line(cosim_cli("review", cut), "before the file ends", "cosim recover")


def test_a_batch_metrics_arguments_are_checked_at_load(tmp_path, built_fmus):
    batch = _study(tmp_path, "b.json", _copy_orch(tmp_path / "qps.json"), grid={"strut.b": [1.0]},
                   metrics=[{"name": "r", "fn": "rms", "signal": "body.top.z.a", "args": {"bogus": 1}}])
    one_line(cosim_cli("batch", batch, "--dry-run"), "metrics[0].args", "'bogus'")


def test_ssp_booleans_and_component_names(tmp_path, built_fmus):
    ssp = tmp_path / "q.ssp"
    assert cosim_cli("export-ssp", _orch(tmp_path), "-o", ssp).returncode == 0
    with zipfile.ZipFile(ssp) as z:
        ssd = z.read("SystemStructure.ssd").decode()
        members = {i.filename: z.read(i) for i in z.infolist()}

    def variant(name, text):
        path = tmp_path / name
        with zipfile.ZipFile(path, "w") as z:
            for m, body in members.items():
                z.writestr(m, text.encode() if m == "SystemStructure.ssd" else body)
        return path

    import re

    first = re.search(r'<ssd:Component [^>]*name="([^"]+)"', ssd).group(1)
    block = re.search(r'<ssd:Component [^>]*name="%s".*?</ssd:Component>' % first, ssd, re.S).group(0)
    twice = ssd.replace(block, block + block.replace(f'name="{first}"', f'name="{first}"', 1), 1)
    one_line(cosim_cli("run", variant("twice.ssp", twice)), f"Component '{first}'", "second component")


# -- a fourth audit, of destroyed files, archive escapes and unbounded reads only ------------------

def test_an_fmu_names_its_library_by_a_c_identifier_not_a_path(tmp_path, built_fmus):
    """modelIdentifier="/elsewhere/CosimMass" made fmpy load a shared library outside the FMU."""
    src = built_fmus["mass"]
    evil = tmp_path / "evil.fmu"
    with zipfile.ZipFile(src) as z, zipfile.ZipFile(evil, "w") as out:
        ident = None
        for item in z.infolist():
            body = z.read(item)
            if item.filename == "modelDescription.xml":
                import re

                ident = re.search(rb'modelIdentifier="([^"]+)"', body).group(1)
                elsewhere = str(tmp_path).encode() + b"/" + ident
                body = body.replace(b'modelIdentifier="' + ident, b'modelIdentifier="' + elsewhere)
            out.writestr(item, body)
    raw = json.loads(QUARTER.read_text())
    raw["track"]["file"] = str(ORCH / raw["track"]["file"])
    raw["instances"]["body"]["fmu"] = str(evil)
    orch = tmp_path / "o.json"
    orch.write_text(json.dumps(raw))
    one_line(cosim_cli("run", orch, "-o", tmp_path / "x.mcap"), "modelIdentifier", "not a C identifier")


def test_a_data_file_an_fmu_reads_is_checked_and_stays_inside_an_ssp(tmp_path, built_fmus):
    """rig.file=/dev/zero spun for ever; an SSP's rig.file read a file outside the archive; a relative
    rig.file was taken from the current folder, not the orchestration's."""
    rig = ORCH / "rig_ballscrew_strut.json"
    one_line(cosim_cli("run", rig, "--set", "rig.profile=file", "--set", "rig.file=/dev/zero", "-o",
                       tmp_path / "x.mcap"), "rig.file", "not a regular file")
    orch = tmp_path / "rig.json"
    orch.write_text(rig.read_text())
    (tmp_path / "prof.csv").write_text("0,0\n0.5,0.001\n1,0\n")
    ssp = tmp_path / "rig.ssp"
    r = cosim_cli("export-ssp", orch, "--set", "rig.profile=file", "--set", "rig.file=prof.csv", "-o", ssp)
    assert r.returncode == 0, r.stderr  # prof.csv next to the orchestration, wherever the command runs
    with zipfile.ZipFile(ssp) as z:
        members = {i.filename: z.read(i) for i in z.infolist()}
    assert "resources/data/rig_prof.csv" in members
    r = cosim_cli("run", ssp, "--stop-time", "0.05", "-o", tmp_path / "in.mcap", "-q")
    assert r.returncode == 0, r.stderr
    evil = tmp_path / "evil.ssp"
    with zipfile.ZipFile(evil, "w") as z:
        for m, body in members.items():
            z.writestr(m, body.replace(b"resources/data/rig_prof.csv", str(tmp_path / "prof.csv").encode()))
    one_line(cosim_cli("run", evil, "-o", tmp_path / "e.mcap"), "rig.file", "not a file in the archive")


def test_a_planted_lock_link_and_a_flagship_folder_of_other_files(tmp_path, built_fmus):
    precious = tmp_path / "precious.txt"
    precious.write_text("PRECIOUS")
    out = tmp_path / "bout"
    out.mkdir()
    (out / ".batch.lock").symlink_to(precious)
    batch = _study(tmp_path, "b.json", _copy_orch(tmp_path / "qps.json"), grid={"strut.b": [1.0]})
    one_line(cosim_cli("batch", batch, "-o", out), ".batch.lock", "is a link")
    assert precious.read_text() == "PRECIOUS"  # was truncated to the batch's pid
    fout = tmp_path / "fout"
    fout.mkdir()
    (fout / "quarter_car_passive.mcap").write_text("mine")
    one_line(cosim_cli("flagship", "--out", fout, "--orchestrations", ORCH), "not a cosim log")
    assert (fout / "quarter_car_passive.mcap").read_text() == "mine"


# -- a fifth audit: second names (hard links), worker-log FIFOs, sizes inside FMU parameters ----------

def test_a_file_cosim_writes_itself_may_not_have_a_second_name(tmp_path, built_fmus):
    """A hard link at .batch.lock, progress.jsonl or NAME.mcap.partial had a user's file truncated or
    overwritten (symlinks were refused, second names were not)."""
    thesis = tmp_path / "thesis.txt"
    thesis.write_text("USER THESIS DATA")
    base = _copy_orch(tmp_path / "qps.json")
    bout = tmp_path / "bout"
    bout.mkdir()
    os.link(thesis, bout / ".batch.lock")
    batch = _study(tmp_path, "b.json", base, grid={"strut.b": [1.0]})
    one_line(cosim_cli("batch", batch, "-o", bout, "-j", "1"), ".batch.lock", "not a regular file of its own")
    oout = tmp_path / "oout"
    (oout / "runs").mkdir(parents=True)
    os.link(thesis, oout / "progress.jsonl")
    opt = _study(tmp_path, "op.json", base, parameters={"strut.b": [0, 20]},
                 objective={"name": "rms", "fn": "rms", "signal": "body.top.z.a"},
                 optimizer={"maxiter": 1, "popsize": 1})
    one_line(cosim_cli("optimize", opt, "-o", oout, "-j", "1"), "progress.jsonl", "hard link")
    notes = tmp_path / "notes.txt"
    notes.write_text("")
    os.link(notes, tmp_path / "t.mcap.partial")
    one_line(cosim_cli("run", QUARTER, "--stop-time", "0.01", "-o", tmp_path / "t.mcap"), "hard link")
    assert thesis.read_text() == "USER THESIS DATA" and notes.read_text() == ""


def test_a_batch_folder_with_a_fifo_for_a_worker_log(tmp_path, built_fmus):
    """A FIFO at workers/worker-0.log hung the batch (the forked worker opened it without a check)."""
    batch = _study(tmp_path, "b.json", _copy_orch(tmp_path / "qps.json"), grid={"strut.b": [1.0]})
    out = tmp_path / "out"
    assert cosim_cli("batch", batch, "-o", out, "-j", "1", "--no-progress").returncode == 0
    spec = json.loads(batch.read_text())
    spec["grid"] = {"strut.b": [1.0, 2.0]}
    batch.write_text(json.dumps(spec))
    log = next((out / "workers").glob("*.log"))
    log.unlink()
    os.mkfifo(log)
    r = cosim_cli("batch", batch, "-o", out, "-j", "1", "--no-progress")
    assert r.returncode == 2 and "not a regular file" in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_sizes_inside_fmu_parameters_are_bounded(tmp_path, built_fmus):
    """A 40 000-coefficient circuit asked for 12.8 GB per matrix; 3 million multisine frequencies made each
    step 0.7 s."""
    ones = " ".join(["1"] * 40)
    one_line(cosim_cli("run", ORCH / "rig_mechatronic_2hz.json", "--stop-time", "0.001", "--set",
                       f"strut.circuit1=tf: 1 / {ones}", "-o", tmp_path / "m.mcap"), "at most degree 20")
    many = " ".join(["1"] * 2000)
    one_line(cosim_cli("run", ORCH / "rig_ballscrew_strut.json", "--stop-time", "0.001", "--set",
                       "rig.profile=multisine", "--set", f"rig.frequencies={many}", "-o", tmp_path / "r.mcap"),
             "at most 1000")


# -- a sixth audit: run folders through links, results that are not files, data files as outputs --------

def test_a_run_folder_that_is_a_link_and_a_result_that_is_not_a_file(tmp_path, built_fmus):
    batch = _study(tmp_path, "b.json", _copy_orch(tmp_path / "qps.json"), grid={"strut.b": [1.0]})
    out = tmp_path / "out"
    assert cosim_cli("batch", batch, "-o", out, "-j", "1", "--no-progress").returncode == 0
    key = next((out / "runs").iterdir())
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "orchestration.json").write_text("mine")
    import shutil

    shutil.rmtree(key)
    key.symlink_to(mine)  # the run's files went into the user's folder
    one_line(cosim_cli("batch", batch, "-o", out, "-j", "1"), "is a link or not a folder")
    assert (mine / "orchestration.json").read_text() == "mine"
    key.unlink()
    key.mkdir()
    os.mkfifo(key / "result.json")  # was read for ever; a link to /dev/zero until memory ran out
    r = cosim_cli("batch", batch, "-o", out, "-j", "1", "--no-progress")
    assert r.returncode == 0 and "0 already finished" in r.stdout, r.stdout + r.stderr
    spec = json.loads(batch.read_text())
    spec["set"]["track.file"] = "/dev/zero"
    batch.write_text(json.dumps(spec))
    one_line(cosim_cli("batch", batch, "--dry-run"), "/dev/zero", "not a regular file")


def test_a_data_file_is_an_input_and_the_default_log_replaces_only_a_log(tmp_path, built_fmus):
    orch = tmp_path / "rig.json"
    orch.write_text((ORCH / "rig_ballscrew_strut.json").read_text())
    prof = tmp_path / "prof.csv"
    prof.write_text("0,0\n0.5,0.001\n1,0\n")
    sets = ("--set", "rig.profile=file", "--set", "rig.file=prof.csv")
    one_line(cosim_cli("run", orch, *sets, "--stop-time", "0.01", "-o", prof), "data file of rig")
    one_line(cosim_cli("export-ssp", orch, *sets, "-o", prof), "data file of rig")
    assert prof.read_text() == "0,0\n0.5,0.001\n1,0\n"
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "rig.mcap").write_text("precious notes")
    one_line(cosim_cli("run", orch, "--stop-time", "0.01", cwd=tmp_path), "not a cosim log", "-o")
    assert (tmp_path / "out" / "rig.mcap").read_text() == "precious notes"


def test_the_track_table_of_a_fixed_grid_is_bounded(tmp_path, built_fmus):
    """9.9e7 steps of the four-axle car (under the step limit) asked for 31.6 GiB of track inputs."""
    one_line(cosim_cli("run", ORCH / "four_axle_S1.json", "--step-size", "1.5e-6", "-o", tmp_path / "x.mcap"),
             "track's 43 inputs", "GiB")


# -- a seventh audit: sub-steps inside an FMU ------------------------------------------------------

@pytest.mark.parametrize("orch, setting, expected", [
    ("rig_ballscrew_strut.json", "rig.bandwidth=1e12", "the servo of bandwidth 1e+12 Hz"),
    ("rig_mechatronic_nonlinear_2hz.json", "strut.b_m=1e-300", "the screw of b_m 1e-300 kg"),
])
def test_an_fmu_refuses_a_step_that_needs_unbounded_sub_steps(tmp_path, built_fmus, orch, setting, expected):
    """A servo bandwidth of 1e12 Hz asked for 2.5e10 RK4 sub-steps per 0.5 ms step, a screw inertance of
    1e-300 kg for 1e149: each run hung in its first step."""
    r = cosim_cli("run", ORCH / orch, "--stop-time", "0.01", "--set", setting, "-o", tmp_path / "x.mcap")
    assert r.returncode == 3, (r.returncode, r.stderr)
    line, = r.stderr.strip().splitlines()
    assert expected in line and "more than 100000" in line and "fmi2DoStep failed at t = 0 s" in line, line


@pytest.fixture
def small_disk(tmp_path):
    """An 8 MiB tmpfs at tmp_path/disk (needs the right to mount: skipped without it)."""
    import subprocess

    disk = tmp_path / "disk"
    disk.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=8m", "tmpfs", str(disk)],
                      capture_output=True).returncode != 0:
        pytest.skip("mounting a small tmpfs needs root")
    yield disk
    subprocess.run(["umount", "-l", str(disk)], capture_output=True)


def test_a_log_never_fills_its_disk(small_disk, built_fmus):
    """A run of 1e8 steps wrote until the disk was full (22 GB): a log that cannot fit even compressed is
    refused before the run, and one that outgrows the disk stops with its reserve left free."""
    one_line(cosim_cli("run", QUARTER, "--stop-time", "25", "--step-size", "1e-4", "-o", small_disk / "q.mcap"),
             "2.5e+05 points of", "free beyond a reserve", "log.decimation")
    assert not list(small_disk.iterdir())
    filler = small_disk / "filler"
    filler.write_bytes(b"\0" * (3 * 2**20 // 2))  # 1.5 MiB: room for the log at 4:1, not at its real ratio
    line = one_line(cosim_cli("run", QUARTER, "--stop-time", "20", "--step-size", "5e-4", "-o", small_disk / "q.mcap"),
                    "writing the log failed at t = ", "is left on its disk", "cosim recover")
    st = os.statvfs(small_disk)
    assert st.f_bavail * st.f_frsize >= 8 * 2**20 // 20 - 300 * 2**10, line  # the reserve, less one chunk
    assert filler.stat().st_size == 3 * 2**20 // 2
    partial = small_disk / "q.mcap.partial"
    one_line(cosim_cli("recover", partial, "-o", small_disk / "r.mcap"), "-o ", "writing the recovered log failed",
             "is untouched")
    assert not (small_disk / "r.mcap").exists()
    r = cosim_cli("recover", partial, "-o", small_disk.parent / "q.mcap")
    assert r.returncode == 0, r.stderr
    from mcap.reader import make_reader
    with open(small_disk.parent / "q.mcap", "rb") as f:
        assert make_reader(f).get_summary().statistics.message_count > 4096


def test_no_command_writes_into_cosims_fmu_cache(tmp_path, built_fmus):
    """layout, design and synthesize --into wrote JSON over the cached built-in FMU their orchestration
    used (named "mass", not by a file), and every later run failed until build-fmus --force."""
    from cosim.fmi.build import cached_path

    mass, controller = cached_path("mass"), cached_path("controller")
    before = mass.read_bytes()
    for args in (("layout", QUARTER, "-o", mass),
                 ("design", "lq", ORCH / "quarter_car_active.json", "-o", controller),
                 ("synthesize", "1000 / 1", "--into", QUARTER, "-o", mass),
                 ("run", QUARTER, "--stop-time", "0.01", "-o", mass.parent / "x.mcap")):
        r = cosim_cli(*args)
        assert r.returncode == 2 and "where cosim keeps its built FMUs" in r.stderr.strip().splitlines()[-1], r.stderr
    assert mass.read_bytes() == before and not (mass.parent / "x.mcap").exists()


def test_a_file_at_the_old_temporary_name_is_never_removed(tmp_path, log):
    """Every writer removed whatever was at .NAME.PID.tmp beside its output; with the same PID (exec) a
    user's file there, even the command's own input log, was deleted."""
    import subprocess
    import sys

    script = (f'echo precious > .y.csv.$$.tmp; cp {log} .l.csv.$$.tmp; '
              f'exec {sys.executable} -m cosim export {log} --csv y.csv')
    r = subprocess.run(["bash", "-c", script], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    kept = sorted(p.name for p in tmp_path.glob(".*.tmp"))
    assert len(kept) == 2 and (tmp_path / kept[1]).read_text() == "precious\n", kept
    assert (tmp_path / "y.csv").stat().st_mode & 0o777 == 0o666 & ~_umask()


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fmu3(path, variables: str, library: bytes | None = None, pad: int = 0):
    """An FMI 3.0 co-simulation FMU of ``variables`` (XML) only: no working library."""
    md = ('<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="3.0" modelName="m" '
          'instantiationToken="{abc}" variableNamingConvention="structured">'
          '<CoSimulation modelIdentifier="m" canHandleVariableCommunicationStepSize="true"/><ModelVariables>'
          '<Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>'
          f'{variables}<Float64 name="y" valueReference="2" causality="output"/></ModelVariables>'
          f'<ModelStructure><Output valueReference="2"/></ModelStructure></fmiModelDescription>' + " " * pad)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", md)
        z.writestr("binaries/x86_64-linux/m.so", library if library is not None else b"\x7fELF")
    orch = path.with_suffix(".json")
    orch.write_text(json.dumps({"instances": {"a": {"fmu": path.name}}, "connections": [], "stop_time": 0.1,
                                "step_size": 0.01}))
    return orch


def test_an_fmus_description_and_arrays_are_bounded_and_its_library_checked(tmp_path):
    """A 100000 × 100000 FMI 3.0 array grew to 6 GB and a MemoryError; a 1.2 MB FMU whose
    modelDescription.xml unzips to 363 MB was read whole (6 GB); a library of four bytes was a traceback."""
    big = _fmu3(tmp_path / "big.fmu", '<Float64 name="u" valueReference="1" causality="input" start="0">'
                '<Dimension start="100000"/><Dimension start="100000"/></Float64>')
    one_line(cosim_cli("layout", big, "-o", tmp_path / "l.json"), "u (100000 × 100000)", "more than 100000")
    many = _fmu3(tmp_path / "many.fmu", '<Float64 name="u" valueReference="1" causality="input" start="0"/>',
                 pad=33 * 2**20)
    one_line(cosim_cli("layout", many, "-o", tmp_path / "l.json"), "modelDescription.xml unzips to 33 MiB",
             "more than the 32 MiB")
    small = _fmu3(tmp_path / "small.fmu", '<Float64 name="u" valueReference="1" causality="input" start="0"/>')
    one_line(cosim_cli("run", small, "-o", tmp_path / "s.mcap"), "small.fmu: its shared library cannot be loaded")
    assert not (tmp_path / "l.json").exists() and not (tmp_path / "s.mcap").exists()


@pytest.mark.parametrize("key, value, expected", [("tolerance", 1e-300, ">= 1e-12"),
                                                  ("max_iterations", 10**9, "<= 1000"),
                                                  ("min_step_size", 1e-300, ">= 1e-09")])
def test_the_implicit_masters_iteration_is_bounded(tmp_path, built_fmus, key, value, expected):
    """tolerance 1e-300 with 1e9 iterations ran for ever (SIGTERM waits for the step); a minimum step of
    1e-300 split steps until a RecursionError."""
    path = _orch(tmp_path, algorithm={"name": "implicit", key: value})
    one_line(cosim_cli("run", path, "--stop-time", "0.05", "-o", tmp_path / "i.mcap"), f"algorithm.{key}", expected)


def test_a_scheduler_that_is_no_dask_scheduler_is_one_line_before_any_folder(tmp_path, built_fmus):
    """--scheduler garbage was a ValueError traceback, a server that never answers hung the batch, and the
    batch's folder was made before."""
    import socket

    study = tmp_path / "b.json"
    study.write_text(json.dumps({"orchestration": str(QUARTER), "grid": {"strut.c": [1000, 2000]}}))
    one_line(cosim_cli("batch", study, "--scheduler", "garbage", "-o", tmp_path / "out"),
             "--scheduler 'garbage': expected a Dask scheduler's address")
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen(1)
        address = f"tcp://127.0.0.1:{silent.getsockname()[1]}"
        one_line(cosim_cli("batch", study, "--scheduler", address, "-o", tmp_path / "out"),
                 f"--scheduler {address}: no Dask scheduler answers there")
    assert not (tmp_path / "out").exists()


def test_values_that_are_not_real_or_finite_numbers(tmp_path, log, built_fmus):
    """A derived value (−b − 1)^0.5 was a complex-number traceback; a ΣY speed of 1e-300 an OverflowError;
    h2_step at a step of 1e-300 printed a warning and inf."""
    study = tmp_path / "b.json"
    study.write_text(json.dumps({"orchestration": str(ORCH / "quarter_car_parallel_inerter.json"),
                                 "grid": {"strut.b": [0]}, "derived": {"x": "(0 - strut.b - 1) ** 0.5"}}))
    one_line(cosim_cli("batch", study, "--dry-run"), "derived.x", "complex number", "expected a real number")
    r = cosim_cli("metrics", log, "--metrics", "sum_y:tyre.load@speed=1e-300,axle_load=1")
    assert r.returncode == 0 and r.stderr == "", r.stderr
    one_line(cosim_cli("metrics", log, "--metrics", "h2_step:body.top.z.a@step=1e-300"), "its value is inf",
             "check its parameters")


def test_numerical_trouble_is_one_line_not_warnings(tmp_path, built_fmus):
    """identify against b = 1e308 printed four numpy warnings and a table of nan (exit 0); a Bott-Duffin
    synthesis that fails printed two warnings before its error."""
    rig = tmp_path / "rig.mcap"
    assert cosim_cli("run", ORCH / "rig_ballscrew_strut.json", "--stop-time", "1", "-o", rig, "-q").returncode == 0
    one_line(cosim_cli("identify", rig, "--admittance", "b ; b=1e308"), "--admittance 'b ; b=1e308'",
             "expected a finite, nonzero admittance")
    num, den = [0.0], [1.0]
    for i in range(8):
        w = 1.0 + 0.37 * i
        a, b = [1, 1.2 * w, w * w], [1, 1.2 * w, 4 * w * w]
        num, den = np.polyadd(np.polymul(num, b), np.polymul(den, a)), np.polymul(den, b)
    text = " ".join(f"{v:.12g}" for v in num) + " / " + " ".join(f"{v:.12g}" for v in den)
    one_line(cosim_cli("synthesize", text, "--method", "bott-duffin", "--electrical"), "bott-duffin")


@pytest.mark.parametrize("workers", ["1", "2"])
def test_critical_speed_stopped_by_sigterm_ends_as_interrupted(tmp_path, built_fmus, workers):
    """SIGTERM during a trial: its cut log was analysed as a run-away, an IndexError traceback, exit 1;
    with a pool, the trials wrote BrokenPipeError tracebacks and leaked semaphores."""
    import signal
    import subprocess
    import sys

    rw = tmp_path / "rw.json"
    assert cosim_cli("vehicle", "restrained-wheelset", "-o", rw).returncode == 0
    p = subprocess.Popen([sys.executable, "-m", "cosim", "critical-speed", str(rw), "--stop-time", "1",
                          "--points", "50", "--workers", workers], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    import time

    time.sleep(4 if workers == "1" else 7)  # inside the coarse grid of 50 trials (about 16 s / 11 s here)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 143 and "Traceback" not in err and "leaked" not in err, (p.returncode, err)
    assert err.strip().splitlines()[-1] == "cosim: critical speed: interrupted by SIGTERM" or workers == "1", err


def test_a_log_with_crafted_metadata_or_many_names_is_read(tmp_path):
    """cosim.fmus '[1,2]', a modelDescription attachment that is no XML and a wall time 'abc' were
    tracebacks in metrics, plot and report; a channel naming 1e5 signals with one twice took minutes."""
    import struct as st
    import time

    odd = _cosim_like(tmp_path / "odd.mcap", ["body.z"], [20] * 50,
                      metadata={"cosim": {"fmus": "[1, 2]"}, "run": {"wall_time_s": "abc"}},
                      attachments={"fmu/cosim_mass/modelDescription.xml": b"<not xml"},
                      data=lambda i: b"\x00\x01\x00\x00" + st.pack("<dd", i * 1e-3, (i % 7) * 0.1))
    for args in (("metrics", odd, "--metrics", "rms:body.z"), ("plot", odd, "--signals", "body.z", "-o", tmp_path / "p.png"),
                 ("report", odd, "-o", tmp_path / "r.html")):
        r = cosim_cli(*args)
        assert r.returncode == 0 and "Traceback" not in r.stderr, (args[0], r.stderr)
    names = [f"a{i}.x" for i in range(100_000)] + ["a99999.x"]
    many = _cosim_like(tmp_path / "many.mcap", names, [28])
    start = time.monotonic()
    one_line(cosim_cli("review", many), "not a cosim log", "'a99999.x' twice")
    assert time.monotonic() - start < 30


# -- an eighth audit: sizes inside parameters, studies and logs ------------------------------------

def test_sizes_of_schedules_profiles_systems_and_study_settings(tmp_path, built_fmus):
    """A 1e6-item circuit schedule made each step 63 ms, 2001 instances took 37 s to plan, a batch's
    critical-speed points of 5e8 and a metric's 1e9 iterations ran out of memory or for ever."""
    one_line(cosim_cli("run", ORCH / "rig_mechatronic_2hz.json", "--stop-time", "0.001", "--set",
                       "strut.schedule=" + ",".join(["0:1"] * 1001), "-o", tmp_path / "s.mcap"),
             "more than the 1000 items")
    many = tmp_path / "many.json"
    many.write_text(json.dumps({"instances": {f"m{i}": {"fmu": "mass"} for i in range(1001)}, "connections": [],
                                "stop_time": 0.01, "step_size": 0.001}))
    one_line(cosim_cli("run", many, "-o", tmp_path / "m.mcap"), "1001 of them, more than the 1000")
    cs = tmp_path / "cs.json"
    cs.write_text(json.dumps({"orchestration": str(ORCH / "restrained_wheelset.json"),
                              "critical_speed": {"min": 40, "max": 120, "points": 500_000_000}}))
    one_line(cosim_cli("batch", cs, "--dry-run"), "critical_speed.points", "at most 1000")
    m = tmp_path / "m.json"
    m.write_text(json.dumps({"orchestration": str(QUARTER), "grid": {"strut.c": [1000]},
                             "metrics": [{"name": "fa", "fn": "fit_admittance", "signal": ["strut.top.z.K",
                                          "strut.top.z.C"], "args": {"iterations": 10**9}}]}))
    one_line(cosim_cli("batch", m, "--dry-run"), "args.iterations", "at most 100000")


def test_a_rig_profile_file_is_read_at_the_speed_of_a_short_one(tmp_path, built_fmus):
    """np.interp copied the strided columns of the table at every call: 5e6 rows made a step 0.46 s."""
    import time

    rows = 2_000_000
    profile = tmp_path / "prof.csv"
    t = np.arange(rows) * 1e-4
    np.savetxt(profile, np.column_stack([t, 0.001 * np.sin(t)]), delimiter=",", header="time,x", comments="")
    start = time.monotonic()
    r = cosim_cli("run", ORCH / "rig_ballscrew_strut.json", "--stop-time", "0.2", "--set", "rig.profile=file",
                  "--set", f"rig.file={profile}", "-o", tmp_path / "r.mcap", "-q")
    assert r.returncode == 0, r.stderr
    assert time.monotonic() - start < 60  # 400 steps; at 0.2 s a step (the copies) it took over 80 s


def test_poles_of_a_long_record_are_found_within_bounded_memory():
    """critical-speed --stop-time 100 at 5 ms built Hankel matrices of 6700 × 13300 and died in the SVD."""
    from cosim.review.analysis import poles

    t = np.arange(0.0, 200.0, 0.005)
    y = np.exp(-0.3 * t) * np.sin(2 * np.pi * 3 * t) + 0.5 * np.exp(-0.1 * t) * np.sin(2 * np.pi * 0.7 * t)
    p = poles(t, y[:, None])
    for s in (-0.3 + 2j * np.pi * 3, -0.1 + 2j * np.pi * 0.7):  # the analytic poles of the record
        assert np.min(np.abs(p - s)) < 1e-3 * abs(s), (s, p[:4])


def test_studies_and_plots_refuse_before_writing(tmp_path, log, built_fmus):
    """batch and optimize left .batch.lock, progress.jsonl, runs/ in cosim's FMU cache before refusing it;
    --source rail_step=nan was taken; plot --kind frf with a one-sample segment was a ValueError."""
    from cosim.fmi.build import cached_path

    cache = cached_path("mass").parent
    one_line(cosim_cli("batch", ORCH / "batch_quarter_car_inerter.json", "-o", cache / "bt"),
             "where cosim keeps its built FMUs")
    one_line(cosim_cli("optimize", ORCH / "optimize_quarter_car_inerter.json", "-o", cache / "opt"),
             "where cosim keeps its built FMUs")
    assert not (cache / "bt").exists() and not (cache / "opt").exists()
    one_line(cosim_cli("run", ORCH / "one_wheel_train_B3.json", "--source", "rail_step=nan", "-o",
                       tmp_path / "b.mcap"), "--source 'rail_step=nan'", "a finite number")
    one_line(cosim_cli("plot", log, "--signals", "body.top.z.a", "strut.force", "--kind", "frf", "--segment",
                       "1e-3", "-o", tmp_path / "p.svg"), "--segment 0.001", "from 16 samples")


# -- a ninth audit: counts of patterns, logs, terms, metrics and columns ---------------------------

def test_patterns_terms_metrics_and_columns_are_counted_before_use(tmp_path, log, built_fmus):
    """300 000 globs in log.signals and 100 000 --signals hung in the matching; a connection summing 1e6
    terms was accepted; 200 000 batch metrics took 64 s and 1.25 GB; a track header of 2e6 columns hung
    in the check for repeated names."""
    one_line(cosim_cli("export", log, "--csv", tmp_path / "x.csv", "--signals",
                       *[f"x{i}.*" for i in range(1001)]), "--signals", "at most 1000 glob patterns")
    assert not (tmp_path / "x.csv").exists()
    raw = json.loads(QUARTER.read_text())
    raw["track"]["file"] = str(ORCH / raw["track"]["file"])
    wide = dict(raw, log={"signals": [f"body.x{i}*" for i in range(1001)]})
    (tmp_path / "s.json").write_text(json.dumps(wide))
    one_line(cosim_cli("run", tmp_path / "s.json", "-o", tmp_path / "s.mcap"), "log.signals",
             "at most 1,000 items, got 1,001")
    summed = json.loads(json.dumps(raw))
    summed["connections"][0]["from"] = [summed["connections"][0]["from"]] * 1001
    (tmp_path / "f.json").write_text(json.dumps(summed))
    one_line(cosim_cli("run", tmp_path / "f.json", "-o", tmp_path / "f.mcap"), "connections[0].from",
             "at most 1,000 items")
    batch = {"orchestration": str(QUARTER), "grid": {"strut.c": [1000]},
             "metrics": [{"name": f"m{i}", "fn": "rms", "signal": "body.top.z.a"} for i in range(1001)]}
    (tmp_path / "b.json").write_text(json.dumps(batch))
    one_line(cosim_cli("batch", tmp_path / "b.json", "--dry-run"), "metrics", "at most 1,000 items")
    track = tmp_path / "wide.csv"
    n = 2_000_000
    track.write_text("distance [m]," + ",".join(f"c{i} [m]" for i in range(n)) + "\n"
                     + ",".join(["0"] * (n + 1)) + "\n" + ",".join(["1"] * (n + 1)) + "\n")
    (tmp_path / "t.json").write_text(json.dumps(dict(raw, track=dict(raw["track"], file=str(track)))))
    one_line(cosim_cli("run", tmp_path / "t.json", "-o", tmp_path / "t.mcap"), "wide.csv", "2000001 columns",
             "at most 1000")


def test_one_selection_of_exact_names_and_globs_is_the_patterns_rule():
    """patterns.select (one pass, a regex of the globs) selects what matches() selects, name by name."""
    from cosim.patterns import matches, select

    names = ["body.top.z.a", "body.top.z.v", "s.y[2]", "s.y[10]", "s.y2", "wheel.x", "a.b*c", "A.top.z.a"]
    pattern_sets = [["body.*"], ["s.y[2]"], ["s.y[12]"], ["*.z.a", "wheel.x"], ["a.b*c"], ["?.top.*"],
                    ["s.y[!2]*"], ["nothing"], ["*"]]
    for pats in pattern_sets:
        assert select(names, pats) == [n for n in names if any(matches(n, p) for p in pats)], pats


def test_logs_read_together_are_counted_and_metrics_go_one_log_at_a_time(tmp_path, log, built_fmus,
                                                                        monkeypatch):
    """compare, plot and report of 8000 logs took GBs and ended in a MemoryError told as a damaged chunk;
    metrics held every log at once."""
    from cosim.logs import records
    from cosim.review.plot import MAX_OVERLAID
    from cosim.review.tables import MAX_COMPARED

    many = []
    for i in range(MAX_COMPARED + 1):
        os.link(log, tmp_path / f"l{i}.mcap")
        many.append(tmp_path / f"l{i}.mcap")
    one_line(cosim_cli("compare", *many), f"{MAX_COMPARED + 1} logs given", f"at most {MAX_COMPARED}")
    one_line(cosim_cli("plot", *many[:MAX_OVERLAID + 1], "--signals", "body.top.z.a", "-o", tmp_path / "p.png"),
             f"at most {MAX_OVERLAID} are plotted together")
    one_line(cosim_cli("report", *many[:MAX_OVERLAID + 1], "-o", tmp_path / "r.html"), "plotted together")
    assert not (tmp_path / "p.png").exists() and not (tmp_path / "r.html").exists()
    r = cosim_cli("metrics", *many[:3], "--metrics", "rms:body.top.z.a", "--json")
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)
    from cosim.logs import read

    a = read(log, signals=["body.top.z.a"])["body.top.z.a"]
    assert [row["run"] for row in rows] == [str(p) for p in many[:3]]
    assert all(row["value"] == pytest.approx(float(np.sqrt(np.mean(a ** 2))), rel=1e-9) for row in rows)

    def no_memory(chunk):
        raise MemoryError

    monkeypatch.setattr(records, "_decompress", no_memory)
    with pytest.raises(MemoryError):  # the machine's limit, not a damaged file
        records.chunk_data(object(), 0)


def test_a_plot_has_at_most_a_hundred_panels():
    from cosim.logs.reader import LogData
    from cosim.review import plot

    t = np.linspace(0.0, 1.0, 50)
    d = LogData(t, {f"s{i}.x": np.sin(t + i) for i in range(plot.MAX_PANELS + 1)})
    with pytest.raises(plot.CosimError, match=f"{plot.MAX_PANELS + 1} signals match; a plot shows at most"):
        plot.figure([("run", d, {})], ["s*"])


def test_vehicle_checks_what_it_writes_and_its_track(tmp_path):
    """--conicity 1e300 --speed 1e-300 wrote a stop_time of 5e303 no run accepts; --track /dev/zero
    was found only by the run."""
    one_line(cosim_cli("vehicle", "four-axle", "--conicity", "1e300", "--speed", "1e-300", "-o",
                       tmp_path / "v.json"), "stop_time", "<= 1e+09")
    one_line(cosim_cli("vehicle", "train", "--track", "/dev/zero", "-o", tmp_path / "v.json"), "/dev/zero",
             "not a regular file")
    assert not (tmp_path / "v.json").exists()


# -- a tenth audit: dimensions, batch expansion, FMU files, log bombs, field names, times ------------

def test_an_array_with_a_zero_dimension_is_counted_by_each_dimension(tmp_path):
    """Dimensions 1e9 × 0 made the element count 0, and the first dimension's 1e9 names were built (3.8 GB)."""
    big = _fmu3(tmp_path / "big.fmu", '<Float64 name="w" valueReference="1" causality="output">'
                '<Dimension start="1000000000"/><Dimension start="0"/></Float64>')
    one_line(cosim_cli("layout", big, "-o", tmp_path / "l.json"), "w (1000000000 × 0)", "more than 100000")


def test_a_batch_is_bounded_by_the_memory_its_runs_hold(tmp_path, built_fmus):
    """A sample n of 1000.0 counted as one; 300 sample keys that are no parameters were checked only after
    10⁶ × 300 values were drawn (7.9 GB); 10⁶ runs of a quarter car (each a copy of the orchestration) did
    not finish in 300 s; a case's train of 100 000 cars was built."""
    metric = [{"name": "r", "fn": "rms", "signal": "body.top.z.a"}]

    def batch(name, **spec):
        (tmp_path / name).write_text(json.dumps({"orchestration": str(QUARTER), "metrics": metric, **spec}))
        return tmp_path / name

    one_line(cosim_cli("batch", batch("n.json", grid={"strut.k": {"from": 1e4, "to": 2e4, "num": 10000}},
                                      sample={"method": "random", "n": 1000.0, "bounds": {"strut.c": [1, 2]}}),
                       "--dry-run"), "1e+07 runs is more than the 1e+06")
    one_line(cosim_cli("batch", batch("k.json", sample={"n": 10, "bounds": {f"k{i}.x": [0, 1] for i in range(300)}}),
                       "--dry-run"), "k0.x")
    one_line(cosim_cli("batch", batch("m.json", sample={"n": 1_000_000, "bounds": {"strut.c": [1, 2]}}), "--dry-run"),
             "1e+06 runs of a 1 kB orchestration", "more than the 1 GiB")
    one_line(cosim_cli("batch", batch("c.json", cases=[{"name": "t", "vehicle": {"kind": "train", "cars": 100000}}]),
                       "--dry-run"), "cases[0].vehicle", "from 1 to 40")


def test_an_fmu_path_that_is_a_pipe_or_a_device_is_refused(tmp_path, built_fmus):
    """A FIFO as the FMU hung run, layout and export-ssp; /dev/zero was read until 10.9 GB."""
    os.mkfifo(tmp_path / "fifo.fmu")
    (tmp_path / "zero.fmu").symlink_to("/dev/zero")
    for name in ("fifo", "zero"):
        spec = tmp_path / f"{name}.json"
        spec.write_text(json.dumps({"instances": {"a": {"fmu": f"{name}.fmu"}}, "connections": [],
                                    "stop_time": 1, "step_size": 0.01}))
        for cmd in (["run", spec, "-o", tmp_path / "x.mcap"], ["layout", spec, "-o", tmp_path / "l.json"],
                    ["export-ssp", spec, "-o", tmp_path / "x.ssp"]):
            one_line(cosim_cli(*cmd), f"{name}.fmu: is not a regular file")


def test_a_chunk_that_inflates_a_thousandfold_is_a_log_bomb(tmp_path, log):
    """A 51 kB log of two zstd chunks, each 248 MiB of zeros, took review to 1 GB and export to a 122 MB CSV."""
    import zlib

    import zstandard
    from mcap.data_stream import RecordBuilder
    from mcap.reader import make_reader
    from mcap.records import Chunk, Header, Message

    with open(log, "rb") as f:
        summary = make_reader(f).get_summary()
        meta = [(m.name, dict(m.metadata)) for m in make_reader(f).iter_metadata() if m.name == "cosim"]
    schema_rec, channel = next(iter(summary.schemas.values())), next(iter(summary.channels.values()))
    b = RecordBuilder()
    b.write(b"\x89MCAP0\r\n")
    Header(profile="ros2", library="x").write(b)
    for rec in (schema_rec, channel):
        rec.write(b)
    from mcap.records import Metadata

    for name, m in meta:
        Metadata(name=name, metadata=m).write(b)
    one = RecordBuilder()
    Message(channel_id=channel.id, sequence=0, log_time=0, publish_time=0,
            data=b"\0" * (4 + 8 * (1 + len(json.loads(channel.metadata["signals"]))))).write(one)
    data = one.end() * 20000
    comp = zstandard.ZstdCompressor(level=19).compress(data)
    assert len(data) > 1000 * len(comp) and len(data) > 2**20
    Chunk(compression="zstd", data=comp, message_end_time=0, message_start_time=0,
          uncompressed_crc=zlib.crc32(data), uncompressed_size=len(data)).write(b)
    bomb = tmp_path / "bomb.mcap"
    bomb.write_bytes(b.end())
    for cmd in (["review", bomb], ["export", bomb, "--csv", tmp_path / "b.csv"]):
        r = cosim_cli(*cmd)  # (a warning first: the file has no summary)
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
        assert "is damaged" in r.stderr and "inflate more than 1000×" in r.stderr
    assert not (tmp_path / "b.csv").exists()


def test_many_signal_names_that_collide_are_named_in_linear_time():
    """20 000 outputs that all sanitise to 'x' took 39 s (each tried x_2, x_3, … again); the names are
    those of the first free suffix, as before."""
    import re
    import time

    from cosim.logs.writer import ros2msg_schema

    def first_free(name, taken):  # the rule, as the quadratic search had it
        f = re.sub(r"_+", "_", re.sub(r"[^a-z0-9_]", "_", name.lower())).rstrip("_") or "v"
        base, k = f, 2
        while f in taken:
            f, k = f"{base}_{k}", k + 1
        taken.add(f)
        return f

    punct = "!#$%&()*+,"
    names = ["x" + "".join(punct[int(d)] for d in str(i)) for i in range(20000)]  # all sanitise to 'x'
    tricky = ["x", "x_2", "x!", "x_2!", "x?", "x_3", "x#", "x_2_2", "x$"]
    start = time.monotonic()
    _, fields = ros2msg_schema({"a": names})
    assert time.monotonic() - start < 10
    assert len(set(fields["a"].values())) == len(names)
    _, fields = ros2msg_schema({"a": tricky, "b!": ["y"], "b?": ["y"], "b_2": ["y"]})
    taken = set()
    assert [fields["a"][n] for n in tricky] == [first_free(n, taken) for n in tricky]
    assert list(fields) == ["a", "b!", "b?", "b_2"]


def test_log_times_that_are_no_run_are_one_line(tmp_path, built_fmus):
    """A stop time past 2554 was a struct.error traceback that left a .partial; reversed, equal or NaN
    times in a crafted log were IndexError / ZeroDivisionError tracebacks in metrics, plot and report."""
    mass = tmp_path / "mass.json"
    mass.write_text(json.dumps({"instances": {"m": {"fmu": "mass"}}, "connections": [], "stop_time": 1,
                                "step_size": 0.01}))
    one_line(cosim_cli("run", mass, "--stop-time", "2e10", "--step-size", "1e8", "-o", tmp_path / "e.mcap"),
             "--stop-time 2e+10", "after 2554")
    assert not list(tmp_path.glob("e.mcap*"))
    from cosim.logs.reader import _check_times

    for times, word in (([0.0, 2.0, 1.0], "decreasing"), ([1.0, 1.0, 1.0], "all equal"),
                        ([0.0, np.nan, 1.0], "not finite")):
        with pytest.raises(Exception, match=word):
            _check_times("x.mcap", np.array(times))
    _check_times("x.mcap", np.array([0.0, 0.5, 1.0, 1.0]))  # a stop's point logged twice is a log


def test_long_patterns_many_connections_and_undrawable_values_are_one_line(tmp_path, log, built_fmus):
    """999 patterns of 60 000 characters ran for over 300 s; 10⁵ connections were validated one by one for
    48 s before their count was checked; values of 1e308 were a matplotlib traceback in report."""
    one_line(cosim_cli("export", log, "--csv", tmp_path / "x.csv", "--signals", "*a" * 600),
             "a pattern of 1200 characters", "at most 1000")
    raw = json.loads(QUARTER.read_text())
    raw["connections"] = raw["connections"] * 40_000
    (tmp_path / "c.json").write_text(json.dumps(raw))
    one_line(cosim_cli("run", tmp_path / "c.json", "-o", tmp_path / "c.mcap"), "connections",
             f"at most 100,000 items, got {len(raw['connections']):,}")
    from cosim.logs.reader import LogData
    from cosim.review import plot

    t = np.linspace(0.0, 1.0, 64)
    huge = LogData(t, {"body.top.z.a": np.where(np.arange(64) % 2, 1e308, -1e308)})
    with pytest.raises(plot.CosimError, match="reaches 1e.308, beyond what can be drawn"):
        plot.figure([("run", huge, {})], ["body.top.z.a"], "psd")


# -- an eleventh audit ----------------------------------------------------------------------------

def test_synthesize_into_refuses_to_write_over_the_log_it_fitted(tmp_path, log):
    """synthesize --from-log L --into O -o L replaced the 10 MB log with the orchestration's JSON."""
    from cosim.errors import CosimError
    from cosim.synthesis import orchestrate

    before = log.read_bytes()
    with pytest.raises(CosimError, match="is the --from-log log"):
        orchestrate.write_into(ORCH / "rig_ballscrew_strut.json", log, "strut", "k || c", {"k": 1.0, "c": 1.0},
                               read=[(log, "the --from-log log")])
    assert log.read_bytes() == before


def test_exact_names_are_any_number_and_globs_are_counted(tmp_path):
    """compare of two logs with 10⁵ signals took 78 s and then blamed a --signals nobody gave: the
    common names went in as 'patterns' and were matched as a list."""
    from cosim.errors import CosimError
    from cosim.patterns import select

    names = [f"i{k}.x" for k in range(100_000)]
    assert select(names, names[::-1]) == names  # exact names: looked up, no count
    assert select(names, [f"i{k}.*" for k in range(1000)])[:2] == ["i0.x", "i1.x"]
    with pytest.raises(CosimError, match="at most 1000 glob patterns, got 1001"):
        select(names, [f"i{k}.*" for k in range(1001)])


def test_resampling_modes_and_workers_are_bounded(tmp_path, log):
    """60 points 1 ns apart in a 0.05 s log resampled onto 5e7 points (2.8 GB in modes, 1.7 GB in metrics);
    modes of 1000 signals built a Hankel matrix beyond 3 GB; --workers 32 started 33 processes (2.5 GB) on
    two cores."""
    from cosim.review.analysis import MAX_UNIFORM, uniform

    t = np.concatenate([np.arange(60) * 1e-9, np.linspace(1e-3, 0.05, 10)])
    grid, (x,), dt = uniform(t, np.sin(t))
    assert grid.size <= MAX_UNIFORM + 1 and grid[-1] == pytest.approx(0.05, rel=1e-4)
    one_line(cosim_cli("modes", log, "--signals", "*"), "signals match", "at most 50")
    one_line(cosim_cli("critical-speed", ORCH / "restrained_wheelset.json", "--workers", "100000"),
             "--workers", "expected at most")
