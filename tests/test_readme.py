"""The README runs as written (issue 15).

Every ``sh`` block of README.md not marked ``<!-- not run by tests/test_readme.py: why -->`` is
run command by command (but the first two: the set-up command and the test command, which CI
runs itself on a fresh clone — the second runs this test), in order, in one temporary folder holding a copy of
``orchestrations/`` (optional ``[...]`` parts left out; runs and studies shortened where the
table below says so).  An example whose output the README shows (a ``sh`` block followed by a
plain block) must print the same numbers, and the numbers the prose quotes are computed again
here from the commands that give them.  So an example that fails, or a quoted number that
drifts, fails CI.
"""
import json
import re
import shlex
import shutil
import subprocess
import sys

import pytest

from conftest import ROOT

README = ROOT / "README.md"
SKIP = "<!-- not run by tests/test_readme.py"

# command prefix -> options appended so that the example runs in seconds ("short stop times")
SHORTER = [
    ("cosim run orchestrations/one_wheel_train_A2.json --algorithm implicit", ["--stop-time", "0.3"]),
    ("cosim run orchestrations/four_axle_S1.json", ["--stop-time", "0.3"]),
    ("cosim run out/pi.ssp", ["--stop-time", "0.5"]),
    ("cosim run out/rig_syn.json", ["--stop-time", "9", "--set", "rig.duration=8", "--set", "rig.f0=1"]),
    ("cosim critical-speed orchestrations/car_002_S1.json", ["--points", "2", "--bracket", "0.3",
                                                              "--stop-time", "1"]),
    ("cosim critical-speed orchestrations/restrained_wheelset.json", ["--points", "2", "--bracket", "0.2"]),
    ("cosim critical-speed out/car_S2_sx.json", ["--points", "2", "--bracket", "0.3", "--stop-time", "1"]),
]


def _table2_short(d):
    d.update(cases=[c for c in d["cases"] if c["name"] in ("CVD / step", "active / class A")],
             grid={"strut.b": [0, 4]}, set={"stop_time": 1.0})
    d["best"]["paper"] = {k: v for k, v in d["best"]["paper"].items() if k in ("CVD / step", "active / class A")}


SHORTER_FILES = {"batch_001_table2.json": _table2_short,
                 "batch_quarter_car_inerter.json": lambda d: d.update(set={"stop_time": 0.5},
                                                                       grid={"strut.b": [0, 6, 320]}),
                 "batch_002_table3.json": lambda d: d.update(cases=d["cases"][:2], critical_speed=dict(
                     d["critical_speed"], points=2, bracket=0.3, stop_time=1.0)),
                 "batch_002_designs.json": lambda d: d.update(cases=d["cases"][5:7], critical_speed=dict(
                     d["critical_speed"], points=2, bracket=0.3, stop_time=1.0)),
                 "batch_002_trains.json": lambda d: d.update(cases=d["cases"][10:12], critical_speed=dict(
                     d["critical_speed"], points=2, bracket=0.3, stop_time=1.0)),
                 "batch_002_S3_cells.json": lambda d: d.update(cases=d["cases"][:2], critical_speed=dict(
                     d["critical_speed"], points=2, bracket=0.3, stop_time=1.0)),
                 "optimize_002_S3_sx.json": lambda d: (d.update(optimizer={"maxiter": 1, "popsize": 1, "seed": 1}),
                                                       d["objective"]["critical_speed"].update(
                                                           points=2, bracket=0.3, stop_time=1.0))}


def blocks() -> list[tuple[int, str, str, bool]]:
    """(line, info string, text, run?) of every fenced block of the README."""
    lines = README.read_text().splitlines()
    out, i = [], 0
    while i < len(lines):
        m = re.match(r"^```(\S*)", lines[i])
        if not m:
            i += 1
            continue
        j = i + 1
        while not lines[j].startswith("```"):
            j += 1
        before = next((x for x in reversed(lines[:i]) if x.strip()), "")
        out.append((i + 1, m.group(1), "\n".join(lines[i + 1:j]), not before.startswith(SKIP)))
        i = j + 1
    opening = [k for k, b in enumerate(out) if b[1] == "sh"][:2]  # set-up and test commands: CI runs them
    return [(ln, info, text, run and k not in opening) for k, (ln, info, text, run) in enumerate(out)]


def commands(text: str) -> list[str]:
    """The commands of a shell block: continuations joined, comments and optional [...] parts
    dropped, ``&&`` chains split."""
    joined = re.sub(r"\\\n\s*", " ", text)
    out = []
    for line in joined.splitlines():
        line = re.sub(r"\s+#\s.*$", "", line).strip()
        line = re.sub(r"\s*\[[^\]]*\]", "", line)
        out += [c.strip() for c in line.split("&&") if c.strip()]
    return out


def runnable() -> list[tuple[int, str, str | None]]:
    """(README line, command, the output block shown after it or None), in README order."""
    bl = blocks()
    out = []
    for k, (line, info, text, run) in enumerate(bl):
        if info != "sh" or not run:
            continue
        shown = bl[k + 1][2] if k + 1 < len(bl) and bl[k + 1][1] == "" else None
        cmds = commands(text)
        out += [(line, c, shown if len(cmds) == 1 else None) for c in cmds]
    return out


def _argv(cmd: str) -> list[str]:
    words = shlex.split(cmd)
    assert words[0] == "cosim", f"README example {cmd!r} is not a cosim command"
    for prefix, extra in SHORTER:
        if cmd.startswith(prefix):
            words += extra
    return [sys.executable, "-m", "cosim", *words[1:]]


def _numbers(text: str, timing=("µs/step",)) -> list[float]:
    """The decimal numbers of an output, less the timing column of a table (the last cell of
    each row under a header naming it; it varies from run to run)."""
    nums, in_table = [], False
    for line in text.strip().splitlines():
        cells = line.split()
        if any(t in cells for t in timing):
            in_table = True
        elif in_table and len(cells) >= 3:
            cells = cells[:-1]
        elif not cells:
            in_table = False
        nums += [float(x) for c in cells for x in re.findall(r"[-+]?\d+\.\d+(?:e[-+]?\d+)?", c)]
    return nums


@pytest.fixture(scope="module")
def workdir(tmp_path_factory, built_fmus):
    d = tmp_path_factory.mktemp("readme")
    shutil.copytree(ROOT / "orchestrations", d / "orchestrations")
    for name, shorten in SHORTER_FILES.items():
        p = d / "orchestrations" / name
        spec = json.loads(p.read_text())
        shorten(spec)
        p.write_text(json.dumps(spec))
    return d


def _run(workdir, cmd: str) -> subprocess.CompletedProcess:
    return subprocess.run(_argv(cmd), cwd=workdir, capture_output=True, text=True, timeout=900)


def test_every_shell_example_runs_in_order_and_prints_what_the_readme_shows(workdir):
    examples = runnable()
    assert len(examples) > 30
    for line, cmd, shown in examples:
        r = _run(workdir, cmd)
        assert r.returncode == 0, f"README.md line {line}: {cmd}\n{r.stderr[-2000:]}"
        assert "Traceback" not in r.stderr, f"README.md line {line}: {cmd}\n{r.stderr[-2000:]}"
        if shown is not None:
            got, want = _numbers(r.stdout), _numbers(shown)
            assert got == pytest.approx(want, rel=2e-4, abs=1e-4), f"README.md line {line}: {cmd} prints\n{r.stdout}"


def _quoted(pattern: str) -> re.Match:
    m = re.search(pattern, README.read_text())
    assert m, f"the README no longer says {pattern!r}"
    return m


def test_quoted_jacobi_a2_divergence(workdir):
    m = _quoted(r"Jacobi on A2 is named at ([\d.]+) ms and runs away at ([\d.]+) ms")
    table = _quoted(r"\| Jacobi diverges at ([\d.]+) ms \(h = 0.1 ms\)")
    r = _run(workdir, "cosim run orchestrations/one_wheel_train_A2.json --algorithm jacobi --step-size 1e-4 "
                      "-o out/A2_jacobi.mcap")
    assert r.returncode == 3
    named = float(r.stderr.split("by t = ")[1].split(" s")[0]) * 1e3
    stop = float(r.stderr.strip().splitlines()[-1].split("at t = ")[1].split(" s")[0]) * 1e3
    assert f"{named:.0f}" == m.group(1) and f"{stop:.2g}" == m.group(2) == table.group(1), (named, stop)


def test_quoted_identify_fit(workdir):
    m = _quoted(r"it recovers k = ([\d.]+) N/m, c = ([\d.]+) N·s/m and\s+b = ([\d.]+) kg")
    assert _run(workdir, "cosim run orchestrations/rig_ballscrew_strut.json -o out/rig_q.mcap").returncode == 0
    r = _run(workdir, "cosim identify out/rig_q.mcap --json")
    fit = json.loads(r.stdout)["fit"]
    assert (f"{fit['k']:.1f}", f"{fit['c']:.1f}", f"{fit['b']:.3f}") == m.groups()


def test_quoted_optimum(workdir):
    m = _quoted(r"optimum found \((\d+) generations[^,]*, [^,]*, (\d+) runs\) is b = ([\d.]+) kg,\s+c = (\d+) N·s/m, with\s+"
                r"([\d.]+) m and RMS acceleration ([\d.]+) m/s²")
    r = _run(workdir, "cosim optimize orchestrations/optimize_quarter_car_inerter.json -o out/opt_q --no-progress")
    assert r.returncode == 0, r.stderr[-2000:]
    tail = re.search(r"(\d+) runs in (\d+) generations", r.stdout)
    rows = {ln.split()[0]: ln.split()[1:] for ln in r.stdout.splitlines() if ln.strip()}
    got = (tail.group(2), tail.group(1), f"{float(rows['strut.b'][0]):.1f}", f"{float(rows['strut.c'][0]):.0f}",
           f"{float(rows['peak_deflection'][1]):.4f}", f"{float(rows['rms_body_acc'][1]):.3f}")
    assert got == m.groups(), r.stdout


def test_ci_runs_the_readmes_test_command():
    """.ci/run ends with the README's second command, as written (the set-up and test command)."""
    sh = [text for _, info, text, _ in blocks() if info == "sh"]
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()
    assert ci[-1].strip() == sh[1].strip(), (ci[-1], sh[1])
