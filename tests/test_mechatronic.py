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
                              vr["current"], vr["circuit_energy_dissipated"]]))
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
    # the circuit's share: resistors R_a and R1 only; the rest is the damper c_m
    assert 0 < out[-1, 5] < dissipated[-1]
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


def y_ms(s, b_m, c_m, z_e):
    return b_m * s + c_m + KM / (RA + s * LA + z_e)


LAYOUT_FORMULAS = {  # 002 Fig. 3 (d)-(g), F/v, written out here
    "MS2": lambda s, k, b, c, Y: k / s + b * s + c * Y / (c + Y),
    "MS3": lambda s, k, b, c, Y: k / s + c + b * s * Y / (b * s + Y),
    "MS4": lambda s, k, b, c, Y: k / s + (b * s + c) * Y / (b * s + c + Y),
}


@pytest.mark.parametrize("layout", list(LAYOUT_FORMULAS))
@pytest.mark.parametrize("f_hz", [2.0, 10.0])
def test_series_layouts_match_their_admittance(layout, f_hz):
    k, b, c, b_m, c_m = 2e4, 60.0, 3000.0, 40.0, 500.0
    t, out = run({"layout": layout, "k": k, "b": b, "c": c, "b_m": b_m, "c_m": c_m, "circuit1": EQ3_NETLIST},
                 f_hz, 1.5 + 4 / f_hz)
    keep = t > 1.5
    w = 2 * np.pi * f_hz
    fit = np.linalg.lstsq(np.column_stack([np.sin(w * t[keep]), np.cos(w * t[keep])]), out[keep, 0], rcond=None)[0]
    measured = fit[0] + 1j * fit[1]
    s = 1j * w
    expected = 0.005 * s * LAYOUT_FORMULAS[layout](s, k, b, c, y_ms(s, b_m, c_m, z_eq3(s)))
    assert abs(abs(measured) / abs(expected) - 1) < 0.01
    assert abs(np.degrees(np.angle(measured / expected))) < 1.0


def test_series_layout_energy_balance():
    t, out = run({"layout": "MS4", "k": 2e4, "b": 60.0, "c": 3000.0, "b_m": 40.0, "c_m": 500.0,
                  "circuit1": EQ3_NETLIST}, 3.0, 2.0, from_rest=True)
    work, stored, dissipated = out[-1, 1], out[-1, 2], out[-1, 3]
    assert abs(work - (stored + dissipated)) <= 0.005 * abs(work)


def test_nonlinear_model_reduces_to_the_linear_one():
    """A stiff, well-damped screw without backlash or friction is the linear MS1 unit."""
    lin = {"b_m": 45.13, "c_m": 200.0, "circuit1": EQ3_NETLIST}
    nl = dict(lin, nonlinear=True, k_s=1e9, c_s=2 * np.sqrt(1e9 * 45.13), epsilon=0.0, F_s=0.0, F_v=0.0)
    _, a = run(lin, 2.0, 1.5, from_rest=True)
    _, b = run(nl, 2.0, 1.5, from_rest=True)
    assert np.max(np.abs(a[3000:, 0] - b[3000:, 0])) <= 0.005 * np.max(np.abs(a[3000:, 0]))


def test_stribeck_friction_seen_at_the_terminal():
    """Slow drive, open circuit, tiny inertance: the force is the friction law f(v) of the screw."""
    p = {"b_m": 1e-3, "c_m": 0.0, "circuit1": "open", "nonlinear": True, "k_s": 1e7, "c_s": 0.0,
         "epsilon": 0.0, "F_s": 16.89, "alpha": 0.8958, "v_s": 15.46e-3, "F_v": 0.0016}
    t, out = run(p, 0.5, 2.0, amp=0.02, h=1e-4)
    w = 2 * np.pi * 0.5
    v = -0.02 * w * np.cos(w * t)  # extension rate: the bottom terminal moves, the top is fixed
    keep = np.abs(v) > 5 * 15.46e-3
    f_law = 16.89 * (0.8958 + (1 - 0.8958) * np.exp(-np.abs(v) / 15.46e-3)) * np.sign(v) + 0.0016 * v
    # force on the top body = -(strut tension) = -f(v)
    assert np.allclose(out[keep, 0], -f_law[keep], rtol=0.02, atol=0.05)


def test_speed_schedule_selects_the_circuit():
    s, vr = slave(built(), params={"circuit1": "open", "circuit2": EQ3_NETLIST, "schedule": "0:1, 30:2"})
    got = []
    for k, speed in enumerate([10.0, 20.0, 40.0, 50.0, 5.0]):
        s.setReal([vr["speed"]], [speed])
        s.doStep(k * 1e-3, 1e-3)
        got.append(s.getReal([vr["active_circuit"]])[0])
    assert got == [1.0, 1.0, 2.0, 2.0, 1.0]
    s.terminate()
    s.freeInstance()
