"""Track files: the CSV format, sampling at each consumer's distance, generators."""
import numpy as np
import pytest

from cosim import tracks as track
from cosim.errors import CosimError
from cosim.orchestration import TrackInput


def test_write_read_round_trip_and_metadata(tmp_path):
    tr = track.bump(0.05, 2.0, 10.0, 50.0)
    p = tr.write(tmp_path / "b.csv", "a bump", {"kind": "bump", "seed": 3})
    back = track.read(p)
    assert np.allclose(back.distance, tr.distance) and np.allclose(back.columns["z"], tr.columns["z"])
    assert back.metadata["description"] == "a bump" and '"seed": 3' in back.metadata["generator"]
    assert back.units["z"] == "m"


def test_step_holds_from_its_distance_on():
    tr = track.step(0.1, at=5.0, length=20.0)
    z, slope = tr.sample("z", np.array([0.0, 4.999, 5.0, 7.0]))
    assert list(z) == [0.0, 0.0, 0.1, 0.1] and np.all(slope == 0)


def test_sine_value_and_rate():
    tr = track.sine(0.02, 10.0, 100.0)
    s = np.array([1.0, 2.5, 7.3])
    z, slope = tr.sample("z", s)
    assert np.allclose(z, 0.02 * np.sin(2 * np.pi * s / 10), atol=1e-6)
    assert np.allclose(slope, 0.02 * 2 * np.pi / 10 * np.cos(2 * np.pi * s / 10), atol=2e-4)


def test_source_uses_each_consumer_offset_and_speed():
    tr = track.sine(0.02, 10.0, 200.0)
    src = track.TrackSource(tr, 20.0, 5.0, [TrackInput("front.road.z.x", "z", 2.5, "x", "w"),
                                            TrackInput("rear.road.z.v", "z", -2.5, "v", "w")])
    t = np.array([0.1, 0.5])
    vals = src.values(t)
    s_f, s_r = 5.0 + 2.5 + 20 * t, 5.0 - 2.5 + 20 * t
    assert np.allclose(vals[:, 0], 0.02 * np.sin(2 * np.pi * s_f / 10), atol=1e-6)
    assert np.allclose(vals[:, 1], 20 * 0.02 * 2 * np.pi / 10 * np.cos(2 * np.pi * s_r / 10), atol=5e-3)


def test_short_track_names_the_consumer():
    src = track.TrackSource(track.step(0.1, 0.0, 50.0), 20.0, 0.0, [TrackInput("tyre.road.z.x", "z", 0.0, "x", "w")])
    with pytest.raises(CosimError, match="tyre.road.z.x needs 0–100 m"):
        src.check_covers(0.0, 5.0, "o.json: track")


@pytest.mark.parametrize("text,msg", [
    ("distance [m],z [m]\n0,0\n", "at least two rows"),
    ("x [m],z [m]\n0,0\n1,1\n", "first column must be 'distance"),
    ("distance [m],z [m]\n0,0\n2,1\n1,1\n", "must not decrease"),
    ("distance [m],z [m]\n0,0\n1,abc\n", "row 3, column 'z \\[m\\]': expected a number"),
])
def test_bad_track_files(tmp_path, text, msg):
    p = tmp_path / "t.csv"
    p.write_text(text)
    with pytest.raises(CosimError, match=msg):
        track.read(p)


def test_iso8608_seed_and_class():
    a, b = track.iso8608("C", length=500, seed=1), track.iso8608("C", length=500, seed=2)
    assert not np.allclose(a.columns["z"], b.columns["z"])
    d = track.iso8608("D", length=500, seed=1)
    assert np.allclose(d.columns["z"], 2 * a.columns["z"])  # class D has 4x the PSD of C: 2x amplitude
    with pytest.raises(CosimError, match="class 'Z'"):
        track.iso8608("Z")
