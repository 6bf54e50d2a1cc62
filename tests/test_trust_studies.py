"""Silent surprises of batches and runs (issue 15): finished Dask runs recomputed after a worker is
lost, an empty grid run without a word, an FMU extraction folder left in the temp directory by
every run."""
import json
import os
import signal
import subprocess
import sys

import pytest

from conftest import ORCH
from cosim.errors import CosimError


def _count_finished(dask_scheduler) -> dict:
    """How often each cosim run reached memory on the scheduler (its own transition log)."""
    n = {}
    for rec in dask_scheduler.transition_log:
        if rec[2] == "memory" and str(rec[0]).startswith("cosim-run"):
            n[str(rec[0])] = n.get(str(rec[0]), 0) + 1
    return n


def test_a_lost_dask_worker_costs_no_finished_run(tmp_path, built_fmus):
    from distributed import Client, LocalCluster

    from cosim.studies import batch
    from cosim.studies.runners import DaskRunner

    spec = {"orchestration": str(ORCH / "quarter_car_passive.json"), "set": {"stop_time": 1.0},
            "grid": {"strut.c": [1000.0 + 100 * i for i in range(8)]},
            "metrics": [{"name": "rms_acc", "fn": "rms", "signal": "body.top.z.a"}], "log": "metrics"}
    (tmp_path / "b.json").write_text(json.dumps(spec))
    b = batch.load(tmp_path / "b.json")
    payloads = [r.payload((tmp_path / "runs" / r.key).resolve(), b.metrics, b.metrics_key, b.log_signals)
                for r in b.runs]
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        done = []

        def kill_a_worker_after_four(row):
            done.append(row)
            if len(done) == 4:
                os.kill(next(iter(client.run(os.getpid).values())), signal.SIGKILL)

        rows = DaskRunner(client).map(payloads, kill_a_worker_after_four)
        finished = client.run_on_scheduler(_count_finished)
    assert [r["status"] for r in rows] == ["ok"] * 8
    assert len(finished) == 8 and set(finished.values()) == {1}, finished  # none computed twice


@pytest.mark.parametrize("axis", [{"from": 0.0, "to": 1.0, "num": 0}, {"from": 1.0, "to": 0.0, "step": 0.1}, []])
def test_an_empty_grid_is_an_error(tmp_path, built_fmus, axis):
    from cosim.studies import batch

    p = tmp_path / "b.json"
    p.write_text(json.dumps({"orchestration": str(ORCH / "quarter_car_passive.json"), "grid": {"strut.c": axis}}))
    with pytest.raises(CosimError, match=r"grid.strut.c"):
        batch.load(p)


def test_fmus_are_extracted_once_per_content_and_reused(tmp_path, built_fmus):
    temp, cache = tmp_path / "temp", tmp_path / "extracted"
    temp.mkdir()
    env = dict(os.environ, TMPDIR=str(temp), COSIM_EXTRACT_CACHE=str(cache))
    run = [sys.executable, "-m", "cosim", "run", str(ORCH / "quarter_car_parallel_inerter.json"), "--stop-time",
           "0.1", "-o", str(tmp_path / "a.mcap"), "-q"]
    assert subprocess.run(run, env=env, capture_output=True).returncode == 0
    first = {d.name: (d / ".cosim-extracted").stat().st_ino for d in cache.iterdir()}
    assert len(first) == 3  # mass, strut, tyre: one folder each
    assert subprocess.run(run, env=env, capture_output=True).returncode == 0
    assert {d.name: (d / ".cosim-extracted").stat().st_ino for d in cache.iterdir()} == first  # reused
    assert not [p for p in temp.iterdir() if p.name.startswith("cosim")]  # nothing left in the temp folder
