"""Property test of the loaders (issue 15): thousands of mutated orchestrations, track files and
``--set`` strings end in a loaded run or in a one-line :class:`CosimError`, never in another
exception (which the command line would print as a traceback).

The mutations start from the shipped orchestrations and tracks; hypothesis chooses where and
how (a value replaced by any JSON value, a key deleted or added, a track cell or line changed,
binary bytes) and shrinks a failure to its smallest case."""
import copy
import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import ORCH
from cosim import orchestration
from cosim.errors import CosimError
from cosim.run import track_source
from cosim.tracks import read as read_track

BASES = ["quarter_car_parallel_inerter.json", "one_wheel_train_B3.json", "rig_mechatronic_2hz.json",
         "restrained_wheelset.json"]
SETTINGS = settings(max_examples=1000, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**20, 10**20)
    | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=12)
    | st.sampled_from(["mass", "body.top", "strut.top.z", "auto", "implicit", "S9", "../x.fmu", "*.m"]),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=8), inner, max_size=3),
    max_leaves=6)


def _nodes(tree, path=()):
    """Every (path, value) of a JSON tree."""
    yield path, tree
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from _nodes(v, (*path, k))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            yield from _nodes(v, (*path, i))


def _mutate(raw, data):
    raw = copy.deepcopy(raw)
    for _ in range(data.draw(st.integers(1, 3))):
        nodes = list(_nodes(raw))
        path, node = data.draw(st.sampled_from(nodes))
        op = data.draw(st.sampled_from(["replace", "delete", "add"]))
        if not path:
            continue
        parent = raw
        for p in path[:-1]:
            parent = parent[p]
        if op == "replace":
            parent[path[-1]] = data.draw(json_values)
        elif op == "delete":
            del parent[path[-1]]
        elif isinstance(node, dict):
            node[data.draw(st.text(max_size=10) | st.sampled_from(["fmu", "parameters", "to", "from"]))] = \
                data.draw(json_values)
        elif isinstance(node, list):
            node.append(data.draw(json_values))
    return raw


def _load_or_refuse(path, seen: dict, **kw):
    try:
        orch = orchestration.load(path, **kw)
        track_source(orch)
    except CosimError as e:
        assert "\n" not in str(e).strip(), str(e)
        seen["refused"] += 1
    else:
        seen["loaded"] += 1


def _both(seen: dict) -> None:
    """The test saw many inputs, and both outcomes (so it is neither all-broken nor all-valid)."""
    assert seen["refused"] + seen["loaded"] >= 1000 and seen["refused"] > 50 and seen["loaded"] > 5, seen


@pytest.fixture(scope="module")
def bases(built_fmus):
    out = {}
    for name in BASES:
        raw = json.loads((ORCH / name).read_text())
        if raw.get("track", {}).get("file"):
            raw["track"]["file"] = str(ORCH / raw["track"]["file"])
        out[name] = raw
    return out


def test_mutated_orchestrations_load_or_are_refused_in_one_line(bases, tmp_path_factory):
    d, seen = tmp_path_factory.mktemp("fuzz_orch"), {"refused": 0, "loaded": 0}

    @SETTINGS
    @given(name=st.sampled_from(BASES), data=st.data())
    def check(name, data):
        p = d / "o.json"
        p.write_text(json.dumps(_mutate(bases[name], data)))
        _load_or_refuse(p, seen)

    check()
    _both(seen)


set_strings = st.one_of(
    st.text(alphabet="abcdefgmkz.=*?[]-+e0123456789 _", max_size=20),
    st.builds(lambda i, p, v: f"{i}.{p}={v}", st.sampled_from(["strut", "body", "tyre", "*", "w*", "", "x"]),
              st.sampled_from(["b", "k", "c", "m", "network", "layout", "", "kt", "x0", "b.c"]),
              st.one_of(st.floats(allow_nan=True).map(repr), st.text(max_size=6), st.integers().map(str),
                        st.sampled_from(["inf", "-inf", "nan", "1e400", "true", "S9", "S1", "''"]))))


def test_mutated_set_strings_load_or_are_refused_in_one_line(bases, tmp_path_factory):
    p, seen = tmp_path_factory.mktemp("fuzz_set") / "car.json", {"refused": 0, "loaded": 0}
    p.write_text(json.dumps(bases["quarter_car_parallel_inerter.json"]))

    @SETTINGS
    @given(sets=st.lists(set_strings, min_size=1, max_size=3))
    def check(sets):
        _load_or_refuse(p, seen, sets=sets)

    check()
    _both(seen)


cells = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(max_size=6),
                  st.sampled_from(["", " ", "1e400", "-0", "0x10", "1,2", "nan"]))
headers = st.sampled_from(["distance [m],z [m]", "distance [m],z [mm]", "distance [km],z [m]", "z [m],distance [m]",
                           "distance [m],z", "distance [m],z [m],z [m]", "distance [m],y [m],cant [mm]", "",
                           "distance [m],left.z [m],right.z [m]"])


@st.composite
def track_texts(draw):
    if draw(st.booleans()) and draw(st.booleans()):
        return draw(st.binary(max_size=64))
    lines = [draw(st.sampled_from(["# description: x", "# generator: {", "#", ""]))]
    header = draw(headers)
    lines.append(header)
    n = max(1, len(header.split(",")))
    for _ in range(draw(st.integers(0, 6))):
        row = [f"{float(k):g}" for k in range(n)] if draw(st.booleans()) else [draw(cells) for _ in range(n)]
        if draw(st.booleans()):
            row = row[:draw(st.integers(0, n))] + [draw(cells) for _ in range(draw(st.integers(0, 2)))]
        lines.append(",".join(row))
    return "\n".join(lines).encode()


def test_mutated_track_files_read_or_are_refused_in_one_line(tmp_path_factory):
    p, seen = tmp_path_factory.mktemp("fuzz_track") / "t.csv", {"refused": 0, "loaded": 0}

    @SETTINGS
    @given(text=track_texts())
    def check(text):
        p.write_bytes(text)
        try:
            read_track(p)
        except CosimError as e:
            assert "\n" not in str(e).strip(), str(e)
            seen["refused"] += 1
        else:
            seen["loaded"] += 1

    check()
    _both(seen)
