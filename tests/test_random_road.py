"""ISO 8608 class C road at 20 m/s: RMS sprung acceleration against the analytic value
from the road PSD and the quarter car's transfer function (computed here)."""
import numpy as np
from scipy.integrate import quad

from conftest import ORCH, cosim_cli
from cosim import tracks as track
from cosim.logs import read

import reference

V = 20.0
G_C = 256e-6  # ISO 8608 class C, Gd(n0 = 0.1 cycle/m) [m³]
N_MIN, N_MAX = 0.011, 2.83


def analytic_rms(ms, mu, k, c, b, kt):
    def integrand(n):
        H = reference.transfer_acc_road(ms, mu, k, c, b, kt, [2 * np.pi * V * n])[0]
        return G_C * (n / 0.1) ** -2 * abs(H) ** 2
    # split at the body and wheel-hop resonances for quad's accuracy
    edges = [N_MIN, 0.02, 0.05, 0.1, 0.3, 0.6, 1.0, N_MAX]
    return np.sqrt(sum(quad(integrand, a, b_, limit=200)[0] for a, b_ in zip(edges[:-1], edges[1:])))


def test_iso8608_class_c_rms_matches_analytic(tmp_path, built_fmus):
    duration = 120.0
    road = tmp_path / "road_C.csv"
    r = cosim_cli("track", "iso8608", "--class", "C", "--speed", V, "--duration", duration, "--seed", 7,
                  "-o", road)
    assert r.returncode == 0, r.stderr
    orch = tmp_path / "qc.json"
    text = (ORCH / "quarter_car_passive.json").read_text().replace("tracks/step_0p1m.csv", str(road))
    orch.write_text(text)
    out = tmp_path / "run.mcap"
    r = cosim_cli("run", orch, "--stop-time", duration, "-o", out, "-q")
    assert r.returncode == 0, r.stderr
    log = read(out)
    keep = log.time >= 10.0  # after the start-up transient
    a = log["body.top.z.a"][keep]
    simulated = np.sqrt(np.mean(a ** 2))
    expected = analytic_rms(317.5, 45.4, 22000.0, 1500.0, 0.0, 192000.0)
    assert abs(simulated - expected) / expected < 0.05, (simulated, expected)


def test_generated_road_has_the_iso_psd(tmp_path):
    """Variance of the synthesised profile equals the PSD integrated over its band."""
    tr = track.iso8608("C", length=4000.0, ds=0.05, seed=3)
    var = np.var(tr.columns["z"][:-1])
    expected = quad(lambda n: track.psd_iso8608(n, G_C), N_MIN, N_MAX)[0]
    assert abs(var - expected) / expected < 0.02
