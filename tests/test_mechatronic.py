"""Mechatronic strut (002 paper eq. 1): admittance, netlist against transfer function, energy, switching."""
import numpy as np
import pytest

from test_fmus import slave

EQ3 = {"C": 5.8875e-7, "L": 0.1717, "R1": 5.0954e-3, "R2": 1.8091e2, "R3": 1.7345e6}
EQ3_NETLIST = "(C + (R2 || R3)) || (L + R1); " + ", ".join(f"{k}={v}" for k, v in EQ3.items())
EQ3_TF = "tf: 180.917 1.699e6 5.040e4 / 1 1.054e3 9.891e6"  # Z_e^sy as printed in the paper
RA, LA, KM = 2.3, 0.7e-3, 70560.0


def z_eq3(s):
    """Z_e of the netlist, written out by hand: (C + (R2 || R3)) || (L + R1)."""
    v = EQ3
    branch1 = 1 / (v["C"] * s) + v["R2"] * v["R3"] / (v["R2"] + v["R3"])
    branch2 = v["L"] * s + v["R1"]
    return branch1 * branch2 / (branch1 + branch2)


def run(params, f_hz, t_end, h=1e-4, amp=0.005, switch_at=None, from_rest=False):
    """Drive the bottom terminal x = amp sin(ωt) (top fixed), or x = amp (1 - cos ωt) from rest;
    record the force on the top body and the energies."""
    s, vr = slave(built(), params=params)
    w = 2 * np.pi * f_hz
    out = []
    for k in range(int(round(t_end / h))):
        t = (k + 1) * h
        if switch_at is not None and abs(t - h - switch_at) < h / 2:
            s.setReal([vr["circuit"]], [2.0])
        if from_rest:
            x, v, a = amp * (1 - np.cos(w * t)), amp * w * np.sin(w * t), amp * w * w * np.cos(w * t)
        else:
            x, v, a = amp * np.sin(w * t), amp * w * np.cos(w * t), -amp * w * w * np.sin(w * t)
        s.setReal([vr["bottom.z.x"], vr["bottom.z.v"], vr["bottom.z.a"]], [x, v, a])
        s.doStep(t - h, h)
        out.append(s.getReal([vr["top.z.F"], vr["work"], vr["energy_stored"], vr["energy_dissipated"],
                              vr["current"]]))
    s.terminate()
    s.freeInstance()
    return h * np.arange(1, len(out) + 1), np.array(out)


_BUILT = {}


def built():
    return _BUILT["path"]


@pytest.fixture(autouse=True)
def _fmu(built_fmus):
    _BUILT["path"] = built_fmus["mechatronic"]


@pytest.mark.parametrize("f_hz", [0.5, 1.0, 2.0, 5.0, 10.0, 20.0])
def test_steady_state_force_matches_the_admittance(f_hz):
    b_m, c_m = 150.0, 800.0
    periods = max(3, int(np.ceil(1.0 * f_hz)))
    t_settle = 1.0  # slowest electrical pole 13 1/s
    t, out = run({"b_m": b_m, "c_m": c_m, "circuit1": EQ3_NETLIST}, f_hz, t_settle + periods / f_hz)
    keep = t > t_settle
    w = 2 * np.pi * f_hz
    fit = np.linalg.lstsq(np.column_stack([np.sin(w * t[keep]), np.cos(w * t[keep])]), out[keep, 0], rcond=None)[0]
    measured = fit[0] + 1j * fit[1]
    s = 1j * w
    Y = b_m * s + c_m + KM / (RA + s * LA + z_eq3(s))  # eq. (1)
    expected = 0.005 * s * Y  # force on the top body = G(s) x_bottom, G = s Y
    assert abs(abs(measured) / abs(expected) - 1) < 0.01
    assert abs(np.degrees(np.angle(measured / expected))) < 1.0


def test_netlist_and_transfer_function_give_the_same_force():
    for f in (2.0, 10.0):
        _, a = run({"b_m": 7.0, "c_m": 7557.0, "circuit1": EQ3_NETLIST}, f, 1.5)
        _, b = run({"b_m": 7.0, "c_m": 7557.0, "circuit1": EQ3_TF}, f, 1.5)
        assert np.max(np.abs(a[:, 0] - b[:, 0])) <= 1e-3 * np.max(np.abs(a[:, 0]))


def test_energy_balance_with_a_circuit_switch():
    """Work in = dissipated + stored, across a switch that keeps the shared inductor's current."""
    params = {"b_m": 100.0, "c_m": 300.0, "k": 2e4,
              "circuit1": "L + R1; L=0.1717, R1=5.0", "circuit2": "(L + R1) || C; L=0.1717, R1=5.0, C=1e-4"}
    t, out = run(params, 3.0, 2.0, switch_at=1.0, from_rest=True)  # from rest: no impulsive start
    work, stored, dissipated = out[:, 1], out[:, 2], out[:, 3]
    assert np.all(np.isfinite(out))
    assert abs(work[-1] - (stored[-1] + dissipated[-1])) <= 0.005 * abs(work[-1])
    # a switch that invented or lost energy (a jump in an inductor current or capacitor voltage)
    # would open the balance: the uncharged capacitor starts empty, the inductor keeps its current


def test_switching_between_table5_circuits_closes_the_energy_balance():
    """Two of the 002 paper's Table 5 circuits (MS1), switched mid-run: no NaN, and the work in
    equals stored + dissipated (Z_e's storage from the positive-real lemma) within 0.5 %."""
    params = {"b_m": 139.8, "c_m": 8182.7,
              "circuit1": "tf: 2.983e7 3.072e7 6.090e7 / 1 7.607e7 7.165e7",   # Table 5, Q_px
              "circuit2": "tf: 3.469e7 8.647e7 6.120e7 / 1 9.686e7 9.996e7"}   # Table 5, Q_py
    _, out = run(params, 5.0, 1.0, h=1e-4, switch_at=0.5, from_rest=True)
    assert np.all(np.isfinite(out))
    work, stored, dissipated = out[-1, 1], out[-1, 2], out[-1, 3]
    assert abs(work - (stored + dissipated)) <= 0.005 * abs(work)
    assert np.all(np.diff(out[:, 3]) >= -1e-9 * abs(work))  # dissipation never runs backwards
