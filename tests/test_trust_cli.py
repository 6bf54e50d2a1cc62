"""Ordinary faults are one line and exit 2; only a bug in cosim is a traceback, and says so (issue 15)."""
import subprocess
import sys

import pytest

from conftest import ORCH, cosim_cli


def one_line(r, *expected):
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    for e in expected:
        assert e in lines[0], (e, lines[0])
    return lines[0]


def test_a_folder_or_a_binary_file_as_the_orchestration(tmp_path):
    one_line(cosim_cli("run", tmp_path), str(tmp_path), "is a folder")
    binary = tmp_path / "car.json"
    binary.write_bytes(bytes(range(256)))
    one_line(cosim_cli("run", binary), str(binary), "not a text file")
    one_line(cosim_cli("batch", tmp_path), "is a folder")


def test_track_and_vehicle_arguments_are_checked(tmp_path):
    one_line(cosim_cli("track", "iso8608", "--ds", "0", "-o", tmp_path / "r.csv"), "--ds", "> 0")
    one_line(cosim_cli("track", "sine", "--wavelength", "-1", "-o", tmp_path / "r.csv"), "--wavelength")
    one_line(cosim_cli("track", "fra", "--ds", "nan", "-o", tmp_path / "r.csv"), "--ds")
    one_line(cosim_cli("vehicle", "train", "--cars", "0", "-o", tmp_path / "t.json"), "--cars", ">= 1")
    one_line(cosim_cli("vehicle", "train", "--layout", "S9", "-o", tmp_path / "t.json"), "'S9'", "expected one of S1, S1-T4, S2", "S2@Q_sx")
    one_line(cosim_cli("vehicle", "four-axle", "--layout", "S9", "-o", tmp_path / "t.json"), "'S9'")
    assert not list(tmp_path.iterdir())


def test_a_closed_output_pipe_is_one_line(tmp_path, built_fmus):
    log = tmp_path / "a.mcap"
    assert cosim_cli("run", ORCH / "quarter_car_passive.json", "-o", log, "--stop-time", "0.2", "-q").returncode == 0
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "review", str(log)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    proc.stdout.close()  # `| head` that has already gone: every write fails with EPIPE
    err = proc.stderr.read()
    assert proc.wait() == 2 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert "pipe was closed" in err


def test_version_and_help_with_units_and_defaults():
    import cosim

    r = cosim_cli("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"cosim {cosim.__version__}"
    text = cosim_cli("track", "--help").stdout
    assert "sample spacing [m] (default: 0.05;" in " ".join(text.split())
    text = " ".join(cosim_cli("run", "--help").stdout.split())
    assert "communication step [s]" in text and "forward speed [m/s]" in text
    text = " ".join(cosim_cli("batch", "--help").stdout.split())
    assert "local worker processes (default: 2)" in text


def test_a_bug_in_cosim_is_a_traceback_that_says_so(monkeypatch, capsys):
    from cosim import cli

    def broken(args):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(cli, "_cmd_review", broken)
    assert cli.main(["review", "x.mcap"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" in err and "ZeroDivisionError: a bug" in err
    assert err.strip().splitlines()[-1].startswith("cosim: this is a bug in cosim")


@pytest.mark.parametrize("errno_name,text", [("ENOSPC", "no space left on the device"), ("EACCES", "Permission denied")])
def test_environment_faults_anywhere_are_one_line(monkeypatch, capsys, errno_name, text):
    import errno
    import os

    from cosim import cli

    def fails(args):
        code = getattr(errno, errno_name)
        raise OSError(code, os.strerror(code), "out/report.html")

    monkeypatch.setattr(cli, "_cmd_review", fails)
    assert cli.main(["review", "x.mcap"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"cosim: error: out/report.html: {text}"
