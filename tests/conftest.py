"""Test set-up: a fresh FMU cache per test session, so every run builds real FMUs."""
import os
import sys
import tempfile
from pathlib import Path

import pytest

_CACHE = tempfile.mkdtemp(prefix="cosim_test_fmus_")
os.environ["COSIM_FMU_CACHE"] = _CACHE
os.environ["COSIM_EXTRACT_CACHE"] = os.path.join(_CACHE, "extracted")  # removed with the session's FMUs

ROOT = Path(__file__).resolve().parents[1]
ORCH = ROOT / "orchestrations"


@pytest.fixture(scope="session")
def built_fmus():
    """The built-in FMUs, built once for the session with pythonfmu."""
    from cosim.fmi import build as fmubuild

    return fmubuild.build()


@pytest.fixture(scope="session")
def c_fmu_files(tmp_path_factory):
    """FMUs from another tool: tests/c_fmu/elements.c compiled with gcc, once per session (tests/c_fmus.py)."""
    import c_fmus

    d = tmp_path_factory.mktemp("c_fmus")
    return {"gain": c_fmus.build("gain", d), "lag": c_fmus.build("lag", d),
            "lag_norollback": c_fmus.build("lag", d, rollback=False)}


def cosim_cli(*args, cwd=None):
    """Run the real command line in a subprocess; returns CompletedProcess."""
    import subprocess

    return subprocess.run([sys.executable, "-m", "cosim", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=dict(os.environ))


_exit = {}


def pytest_sessionfinish(session, exitstatus):
    _exit["status"] = int(exitstatus)


def pytest_unconfigure(config):
    """End without interpreter teardown once pytest has reported (see cosim.cli.entry: the
    pythonfmu library's static state can corrupt the heap when destroyed after finalisation)."""
    if "status" in _exit:
        import shutil

        shutil.rmtree(_CACHE, ignore_errors=True)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_exit["status"])


@pytest.fixture(scope="session")
def log(tmp_path_factory, built_fmus):
    """A complete 0.3 s log of the passive quarter car (the trust tests read it, never change it)."""
    path = tmp_path_factory.mktemp("log") / "L.mcap"
    r = cosim_cli("run", ORCH / "quarter_car_passive.json", "--stop-time", "0.3", "-o", path, "-q")
    assert r.returncode == 0, r.stderr
    return path
