"""A worker process that dies on every attempt: its run is retried once, then marked failed,
and the rest of the batch finishes.  The crash is real: an FMU (built here with pythonfmu) that
kills its own process with SIGKILL during a step, as a segfaulting FMU would."""
import json
import subprocess
import sys
import textwrap

import pyarrow.parquet as pq

from conftest import cosim_cli
from cosim.fmi.build import complete_model_description

SLAVE = '''
import os
import signal

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class CosimTestCrasher(Fmi2Slave):
    """Output y = t; kills its own process at t >= crash_at (off when crash_at < 0)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.crash_at = -1.0
        self.y = 0.0
        self.register_variable(Real("crash_at", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.y = current_time + step_size
        if 0.0 <= self.crash_at <= current_time:
            os.kill(os.getpid(), signal.SIGKILL)
        return True
'''


def test_worker_that_dies_twice_fails_its_run_only(tmp_path, built_fmus):
    script = tmp_path / "cosim_test_crasher.py"
    script.write_text(textwrap.dedent(SLAVE))
    build = subprocess.run([sys.executable, "-c", "import sys; from pythonfmu.builder import FmuBuilder; "
                            "FmuBuilder.build_FMU(sys.argv[1], dest=sys.argv[2])", str(script), str(tmp_path)],
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    fmu = tmp_path / "CosimTestCrasher.fmu"
    complete_model_description(fmu, {"y": []}, {})
    (tmp_path / "crasher.json").write_text(json.dumps({
        "description": "one FMU that may crash", "instances": {"crasher": {"fmu": "CosimTestCrasher.fmu"}},
        "connections": [], "stop_time": 0.2, "step_size": 0.001}))
    (tmp_path / "batch.json").write_text(json.dumps({
        "orchestration": "crasher.json",
        "cases": [{"name": "fine", "set": {}}, {"name": "crashes", "set": {"crasher.crash_at": 0.05}},
                  {"name": "fine too", "set": {"crasher.crash_at": -1.0}}],
        "metrics": [{"name": "rms_y", "fn": "rms", "signal": "crasher.y"}]}))
    out = tmp_path / "out"
    r = cosim_cli("batch", tmp_path / "batch.json", "-o", out, "-j", "2", "--no-progress")
    assert r.returncode == 1, r.stderr
    rows = {x["case"]: x for x in pq.read_table(out / "summary.parquet").to_pylist()}
    assert rows["fine"]["status"] == "ok" and rows["fine too"]["status"] == "ok"
    assert rows["fine"]["rms_y"] > 0.1
    bad = rows["crashes"]
    assert bad["status"] == "failed" and bad["attempts"] == 2
    assert bad["error"].count("killed by signal 9 (SIGKILL)") == 2, bad["error"]
    assert "attempt 1" in bad["error"] and "attempt 2" in bad["error"]
