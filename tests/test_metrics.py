"""Comfort and safety metrics against the standards' formulas and hand calculations."""
import numpy as np
import pytest
from scipy.signal import sosfreqz

from cosim.review import metrics


def iso_weighting(f, f1, f2, f3, f4, q4, f5=None, q5=None, f6=None, q6=None):
    """ISO 2631-1 Annex A written out as the standard does: |Hh·Hl·Ht·Hs| at f [Hz] (complex)."""
    s = 2j * np.pi * np.asarray(f, dtype=float)
    w1, w2, w3, w4 = (2 * np.pi * x for x in (f1, f2, f3, f4))
    hh = 1 / (1 + np.sqrt(2) * w1 / s + (w1 / s) ** 2)  # high pass, Butterworth
    hl = 1 / (1 + np.sqrt(2) * s / w2 + (s / w2) ** 2)  # low pass, Butterworth
    ht = (1 + s / w3) / (1 + s / (q4 * w4) + (s / w4) ** 2)  # acceleration-velocity transition
    hs = 1.0
    if f5 is not None:
        w5, w6 = 2 * np.pi * f5, 2 * np.pi * f6
        hs = (1 + s / (q5 * w5) + (s / w5) ** 2) / (1 + s / (q6 * w6) + (s / w6) ** 2) * (w5 / w6) ** 2
    return hh * hl * ht * hs


WK = dict(f1=0.4, f2=100, f3=12.5, f4=12.5, q4=0.63, f5=2.37, q5=0.91, f6=3.35, q6=0.91)
WD = dict(f1=0.4, f2=100, f3=2.0, f4=2.0, q4=0.63)
WB = dict(f1=0.4, f2=100, f3=16, f4=16, q4=0.63, f5=2.5, q5=0.8, f6=4, q6=0.8)  # EN 12299 / ISO 2631-4
BAND = np.logspace(np.log10(0.5), np.log10(80), 400)


@pytest.mark.parametrize("name,params", [("Wk", WK), ("Wd", WD), ("Wb", WB)])
@pytest.mark.parametrize("fs", [1000.0, 2000.0, 4000.0])
def test_digital_weighting_within_half_a_decibel_of_the_standard(name, params, fs):
    _, h = sosfreqz(metrics.weighting_sos(name, fs), worN=BAND, fs=fs)
    err_db = 20 * np.log10(np.abs(h) / np.abs(iso_weighting(BAND, **params)))
    assert np.max(np.abs(err_db)) < 0.5, f"{name} at {fs} Hz: {np.max(np.abs(err_db)):.3f} dB"


def test_weighting_formulas_give_the_standards_tabulated_values():
    """ISO 2631-1 Table 3 (Wk, Wd × 1000 at 1, 2, 4, 8, 16 Hz) within 1 %."""
    f = [1.0, 2.0, 4.0, 8.0, 16.0]
    assert np.abs(metrics.weighting_response("Wk", f)) == pytest.approx([0.482, 0.531, 0.967, 1.036, 0.768], rel=0.01)
    assert np.abs(metrics.weighting_response("Wd", f)) == pytest.approx([1.011, 0.890, 0.512, 0.253, 0.125], rel=0.01)
    for name, p in (("Wk", WK), ("Wd", WD), ("Wb", WB)):
        assert metrics.weighting_response(name, BAND) == pytest.approx(iso_weighting(BAND, **p), rel=1e-9)


def test_band_edge_a_log_sampled_too_slowly_cannot_reach():
    """At 500 Hz the bilinear filter is still within 0.5 dB up to 70 Hz but not at 80 Hz (documented);
    at 200 Hz the 100 Hz band limit is at the Nyquist frequency and the filter is refused."""
    _, h = sosfreqz(metrics.weighting_sos("Wk", 500.0), worN=BAND, fs=500.0)
    err = np.abs(20 * np.log10(np.abs(h) / np.abs(iso_weighting(BAND, **WK))))
    assert err[BAND <= 70].max() < 0.5 and err[-1] > 0.5
    with pytest.raises(ValueError, match="Nyquist"):
        metrics.weighting_sos("Wk", 200.0)


def test_weighted_rms_of_a_sine():
    fs, f, a = 1000.0, 6.0, 0.8
    t = np.arange(int(120 * fs)) / fs
    x = a * np.sin(2 * np.pi * f * t)
    expected = a / np.sqrt(2) * abs(iso_weighting(f, **WK))
    y = metrics.weight(x, fs, "Wk")[int(20 * fs):]  # past the 0.4 Hz high pass's transient
    assert np.sqrt(np.mean(y ** 2)) == pytest.approx(expected, rel=2e-3)
    assert metrics.weighted_rms(x, fs, "Wk") == pytest.approx(expected, rel=0.02)


def sperling_b_by_hand(f):
    return 0.588 * np.sqrt((1.911 * f ** 2 + (0.25 * f ** 2) ** 2)
                           / ((1 - 0.277 * f ** 2) ** 2 + (1.563 * f - 0.0368 * f ** 3) ** 2))


def test_sperling_wz_of_a_sine_and_of_two():
    fs, T = 200.0, 10.0
    t = np.arange(int(T * fs)) / fs
    a, f = 0.5, 2.0  # m/s², Hz: a whole number of periods in 10 s
    x = a * np.sin(2 * np.pi * f * t)
    by_hand = ((100 * a) ** 3 * sperling_b_by_hand(f) ** 3) ** 0.1  # amplitude in cm/s²
    assert metrics.sperling_wz(x, fs) == pytest.approx(by_hand, rel=1e-9)
    # the classical form 0.896 (A³/f · F(f))^0.1, F = 0.325 f² for 0.5-5.9 Hz, agrees within 1 %
    assert metrics.sperling_wz(x, fs) == pytest.approx(0.896 * ((100 * a) ** 3 / f * 0.325 * f ** 2) ** 0.1, rel=0.01)
    x2 = x + 0.3 * np.cos(2 * np.pi * 7.5 * t)
    two = ((50 * sperling_b_by_hand(2.0)) ** 3 + (30 * sperling_b_by_hand(7.5)) ** 3) ** 0.1
    assert metrics.sperling_wz(x2, fs) == pytest.approx(two, rel=1e-9)
    assert metrics.sperling_wz(x, fs, "lateral") == pytest.approx(((50 * 1.25 * sperling_b_by_hand(2.0)) ** 3) ** 0.1)


def test_n_mv_of_three_sines():
    """Each 5 s RMS of a steady sine is A·|W(f)|/√2; N_MV = 6·sqrt(sum of squares of the 95th
    percentiles), with the weightings' formulas written in this test."""
    fs, T = 500.0, 300.0
    t = np.arange(int(T * fs)) / fs
    ax, ay, az = (A * np.sin(2 * np.pi * f * t) for A, f in ((0.3, 1.0), (0.2, 2.0), (0.5, 4.0)))
    rx = 0.3 * abs(iso_weighting(1.0, **WD)) / np.sqrt(2)
    ry = 0.2 * abs(iso_weighting(2.0, **WD)) / np.sqrt(2)
    rz = 0.5 * abs(iso_weighting(4.0, **WB)) / np.sqrt(2)
    by_hand = 6 * np.sqrt(rx ** 2 + ry ** 2 + rz ** 2)
    assert metrics.n_mv(ax, ay, az, fs) == pytest.approx(by_hand, rel=2e-3)
    with pytest.raises(ValueError, match="5 s window"):
        metrics.n_mv(ax[:100], ay[:100], az[:100], fs)


def test_settling_time_two_percent():
    dt, tau = 1e-3, 0.5
    t = np.arange(0, 10, dt)
    y = np.exp(-t / tau)
    assert metrics.settling_time(t, y, y_final=0.0) == pytest.approx(tau * np.log(50), abs=dt)
    y2 = y.copy()
    y2[(t >= 3.0) & (t < 3.2)] += 0.05  # a late excursion beyond 2 % of max|y| = 1
    assert metrics.settling_time(t, y2, y_final=0.0) == pytest.approx(3.2, abs=dt)
    assert np.isnan(metrics.settling_time(t, np.sin(t)))  # never settles


def test_train_settling_time_and_j0_of_known_responses():
    """Decaying cosines e^{-t/τ}·cos(ωt): each settles when its envelope falls to 2 %, at τ·ln 50
    (to within the last crossing of the oscillation); a train settles with its slowest car, J0 is
    the mean over the speeds (002 eq. 2)."""
    dt = 1e-3
    t = np.arange(0, 20, dt)
    taus = [0.4, 0.9, 1.7]
    cars = np.column_stack([np.exp(-t / tau) * np.cos(2 * np.pi * 3 * t) for tau in taus])
    each = [metrics.settling_time(t, cars[:, k], 0.0) for k in range(3)]
    for got, tau in zip(each, taus):
        assert tau * np.log(50) - 1 / 3 <= got <= tau * np.log(50) + dt
    assert metrics.train_settling_time(t, cars) == max(each)
    assert metrics.j0(each) == pytest.approx(np.mean(each))
    assert np.isnan(metrics.j0([1.0, float("nan")]))


def test_sum_y_moving_average_and_gm_tt0088_limit():
    assert metrics.sum_y_limit(96e3) == pytest.approx(42e3)  # 003 paper: 96 kN axle load, 42 kN limit
    dt, v = 1e-3, 20.0  # 2 m at 20 m/s = 100 samples
    left = np.zeros(2000)
    left[500:550] = 30e3  # a 1 m long 30 kN spike: half of a 2 m window
    right = np.full(2000, 5e3)
    r = metrics.sum_y([left, right], dt, v, axle_load=96e3)
    assert r["window_samples"] == 100
    assert r["peak"] == pytest.approx(5e3 + 30e3 * 50 / 100)
    assert r["ratio"] == pytest.approx(20e3 / 42e3)


def test_wear_number_tyre_load_and_working_space():
    assert metrics.wear_number([1000.0, 2000.0], [0.002, 0.001], [500.0, -400.0], [0.004, -0.005]) == \
        pytest.approx([1000 * 0.002 + 500 * 0.004, 2000 * 0.001 + 400 * 0.005])
    t = np.arange(0, 2, 1e-3)
    f = 3560.0 + 800.0 * np.sin(2 * np.pi * 5 * t)
    assert metrics.dynamic_tyre_load(f, static=3560.0) == pytest.approx(800 / np.sqrt(2), rel=1e-9)
    ws = metrics.working_space(0.03 * np.sin(2 * np.pi * 5 * t))
    assert ws["peak"] == pytest.approx(0.03, rel=1e-6) and ws["rms"] == pytest.approx(0.03 / np.sqrt(2), rel=1e-9)


def test_psd_of_a_sine_integrates_to_its_mean_square():
    fs = 1000.0
    t = np.arange(int(20 * fs)) / fs
    f, p = metrics.psd(2.0 * np.sin(2 * np.pi * 10 * t), fs, segment=2.0)
    assert f[np.argmax(p)] == pytest.approx(10.0)
    assert np.trapezoid(p, f) == pytest.approx(2.0 ** 2 / 2, rel=0.02)
