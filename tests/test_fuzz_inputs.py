"""Property test of the loaders (issues 15 and 28): thousands of mutated orchestrations, track files,
``--set`` strings, SSP archives, FMU zips and batch files end in a loaded run or in a one-line
:class:`CosimError`, never in another exception (which the command line would print as a traceback),
and a loaded SSP never names a file outside its archive.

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


def _tally(seen: dict, load):
    """``load()``'s result, counted as loaded; or None, counted as refused, when it raised a one-line
    CosimError (any other exception fails the example)."""
    try:
        result = load()
    except CosimError as e:
        assert "\n" not in str(e).strip(), str(e)
        seen["refused"] += 1
        return None
    seen["loaded"] += 1
    return result


def _loaded_ssp(p):
    from cosim.ssp import read as ssp_read

    orch = ssp_read.load(p)
    track_source(orch)
    return orch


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
        _tally(seen, lambda: read_track(p))

    check()
    _both(seen)


FEW = settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
NASTY = ["../x.fmu", "/etc/passwd", "resources/../../x.fmu", "abc", "1e400", "nan", "-1", "", "0",
         "resources/mass.fmu", "application/x-fmu-sharedlibrary", "2.0", "3.0", "{", "[]"]
ZIP_NAMES = ["../evil.txt", "/abs.txt", "a/../../b.txt", "resources/../../c.txt", "C:/d.txt", "resources/x.fmu"]


def _few_both(seen: dict) -> None:
    assert seen["refused"] + seen["loaded"] >= 150 and seen["refused"] > 15 and seen["loaded"] > 3, seen


def _mutate_xml(text: bytes, data) -> bytes:
    """An XML document with attributes replaced or removed, elements removed or doubled, or its
    cosim annotation's JSON mutated."""
    from lxml import etree

    root = etree.fromstring(text)
    for _ in range(data.draw(st.integers(1, 3))):
        nodes = list(root.iter())
        node = data.draw(st.sampled_from(nodes))
        op = data.draw(st.sampled_from(["attr", "drop_attr", "drop", "double", "text"]))
        if op == "attr":
            name = data.draw(st.sampled_from(sorted(node.attrib) or ["name"]))
            node.set(name, data.draw(st.sampled_from(NASTY) | st.text(alphabet="abc./01e-+", max_size=8)))
        elif op == "drop_attr" and node.attrib:
            del node.attrib[data.draw(st.sampled_from(sorted(node.attrib)))]
        elif op in ("drop", "double") and node.getparent() is not None:
            parent = node.getparent()
            if op == "drop":
                parent.remove(node)
            else:
                parent.append(copy.deepcopy(node))
        elif op == "text" and node.text and node.text.strip().startswith("{"):
            try:
                node.text = json.dumps(_mutate(json.loads(node.text), data))
            except ValueError:
                node.text = "{"
    return etree.tostring(root)


def _zip(path, members: dict, data) -> None:
    """Write ``members`` as a zip, perhaps with a hostile member added or one left out."""
    import zipfile

    members = dict(members)
    if data.draw(st.booleans()) and data.draw(st.booleans()):
        members[data.draw(st.sampled_from(ZIP_NAMES))] = b"x"
    if data.draw(st.integers(0, 9)) == 0:
        members.pop(data.draw(st.sampled_from(sorted(members))))
    with zipfile.ZipFile(path, "w") as z:
        for name, blob in members.items():
            z.writestr(name, blob)
    if data.draw(st.integers(0, 9)) == 0:  # a truncated download
        blob = path.read_bytes()
        path.write_bytes(blob[: data.draw(st.integers(0, len(blob)))])


@pytest.fixture()
def extract_cache(tmp_path, monkeypatch):
    """Mutated archives are unzipped into a cache of the test's own."""
    monkeypatch.setenv("COSIM_EXTRACT_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _members(path) -> dict:
    import zipfile

    with zipfile.ZipFile(path) as z:
        return {n: z.read(n) for n in z.namelist()}


def test_mutated_ssp_archives_load_or_are_refused_and_stay_inside(built_fmus, tmp_path, extract_cache):
    from cosim.ssp import write as ssp_write

    ssp = ssp_write.export(ORCH / "quarter_car_passive.json", tmp_path / "q.ssp")
    members, seen = _members(ssp), {"refused": 0, "loaded": 0}

    @FEW
    @given(data=st.data())
    def check(data):
        p = tmp_path / "m.ssp"
        _zip(p, dict(members, **{"SystemStructure.ssd": _mutate_xml(members["SystemStructure.ssd"], data)}), data)
        orch = _tally(seen, lambda: _loaded_ssp(p))
        if orch is not None:
            for info in orch.fmus.values():  # everything it runs is inside the extracted archive
                assert extract_cache.resolve() in info.path.resolve().parents, info.path
            if orch.track:
                assert extract_cache.resolve() in orchestration.track_file(orch).resolve().parents

    check()
    _few_both(seen)


def test_mutated_fmu_zips_load_or_are_refused_in_one_line(built_fmus, bases, tmp_path, extract_cache):
    members, seen = _members(built_fmus["mass"]), {"refused": 0, "loaded": 0}
    raw = copy.deepcopy(bases["quarter_car_parallel_inerter.json"])
    raw["instances"]["body"]["fmu"] = str(tmp_path / "m.fmu")
    orch_path = tmp_path / "o.json"
    orch_path.write_text(json.dumps(raw))

    @FEW
    @given(data=st.data())
    def check(data):
        md = _mutate_xml(members["modelDescription.xml"], data) if data.draw(st.booleans()) else \
            members["modelDescription.xml"]
        _zip(tmp_path / "m.fmu", dict(members, **{"modelDescription.xml": md}), data)
        _load_or_refuse(orch_path, seen)

    check()
    _few_both(seen)


BATCHES = ["batch_quarter_car_inerter.json", "batch_001_table2.json", "batch_quarter_car_layouts.json"]


def test_mutated_batch_files_load_or_are_refused_in_one_line(built_fmus, tmp_path):
    from cosim.studies import batch

    raws = {}
    for name in BATCHES:
        raw = json.loads((ORCH / name).read_text())
        raw["orchestration"] = str(ORCH / raw["orchestration"])
        raws[name] = raw
    seen = {"refused": 0, "loaded": 0}

    @FEW
    @given(name=st.sampled_from(BATCHES), data=st.data())
    def check(name, data):
        p = tmp_path / "b.json"
        p.write_text(json.dumps(_mutate(raws[name], data)))
        _tally(seen, lambda: batch.load(p))

    check()
    _few_both(seen)
