"""Metric specs over log data: parsing, signals, parameters, the track speed from the metadata."""
import json

import numpy as np
import pytest

from cosim.review import logmetrics
from cosim.errors import CosimError
from cosim.logs import LogData


def log_of(signals: dict, dt=1e-3, speed=None):
    n = len(next(iter(signals.values())))
    meta = {"cosim": {"track": json.dumps({"speed": speed} if speed else {})}}
    return LogData(np.arange(n) * dt, {k: np.asarray(v, float) for k, v in signals.items()}, meta)


def test_sum_y_spec_takes_the_speed_from_the_track_and_the_axle_load_from_the_spec():
    left = np.zeros(3000)
    left[1000:1050] = 30e3  # 1 m at 20 m/s, h = 1 ms: half of the 2 m window
    right = np.full(3000, 5e3)
    d = log_of({"ws.left.y.F": left, "ws.right.y.F": right}, speed=20.0)
    r = logmetrics.evaluate(logmetrics.parse("sum_y:ws.left.y.F,ws.right.y.F@axle_load=96000"), d)
    assert r["value"] == pytest.approx(5e3 + 15e3) and r["unit"] == "N"
    r = logmetrics.evaluate(logmetrics.parse("sum_y_ratio:ws.left.y.F,ws.right.y.F@axle_load=96000,speed=10"), d)
    assert r["value"] == pytest.approx((5e3 + 30e3 * 50 / 200) / 42e3)  # 2 m at 10 m/s: 200 samples
    with pytest.raises(CosimError, match="axle_load"):
        logmetrics.evaluate(logmetrics.parse("sum_y:ws.left.y.F"), d)
    with pytest.raises(CosimError, match="track speed"):
        logmetrics.evaluate(logmetrics.parse("sum_y:ws.left.y.F@axle_load=1"), log_of({"ws.left.y.F": left}))


def test_n_mv_spec_with_a_direction_not_logged_and_wear_number():
    fs = 500.0
    t = np.arange(int(60 * fs)) / fs
    d = log_of({"az": 0.5 * np.sin(2 * np.pi * 4 * t), "tx": np.full(t.size, 1000.0), "gx": np.full(t.size, 0.002),
                "ty": np.full(t.size, 500.0), "gy": np.full(t.size, 0.004)}, dt=1 / fs)
    from test_metrics import WB, iso_weighting

    r = logmetrics.evaluate(logmetrics.parse("n_mv:-,-,az"), d)
    assert r["value"] == pytest.approx(6 * 0.5 * abs(iso_weighting(4.0, **WB)) / np.sqrt(2), rel=2e-3)
    r = logmetrics.evaluate(logmetrics.parse("wear_number:tx,gx,ty,gy"), d)
    assert r["value"] == pytest.approx(1000 * 0.002 + 500 * 0.004)


def test_bad_specs_are_named():
    for text, msg in (("nonsense:x", "unknown metric"), ("n_mv:a,b", "expected 3 signal"),
                      ("rms:x@scale", "key=value"), ("rms", "expected 1 signal")):
        with pytest.raises(CosimError, match=msg):
            logmetrics.parse(text)
    d = log_of({"x": np.ones(10)})
    with pytest.raises(CosimError, match="'y' is not in the log"):
        logmetrics.evaluate(logmetrics.parse("rms:y"), d)
    with pytest.raises(CosimError, match="Nyquist"):
        logmetrics.evaluate(logmetrics.parse("iso2631_wk:x"), log_of({"x": np.ones(1000)}, dt=0.01))
