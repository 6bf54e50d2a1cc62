"""Rail vehicle orchestrations: restrained wheelset, the 002 car and trains, the 003 four-axle vehicle.

Each function returns an orchestration (a JSON-ready dict) assembled from the
built-in body, strut and contact FMUs; ``cosim vehicle …`` writes them to
files.  Naming inside one car (prefix ``cNN_`` in trains): ``body``,
``bogie1``/``bogie2`` (front/rear), ``ws1`` … ``ws4`` (front to rear),
``rail1`` … ``rail4`` (their contacts), and at each suspension point a
three-axis ``suspension`` element (a network per axis x, y, z): ``p{j}{l,r}``
between bogie and wheelset j, ``s{i}{l,r}`` between body and bogie i.  Where a
layout needs one-axis FMUs (the mechatronic MS1), each axis is its own strut,
``p{j}{l,r}{x,y,z}``; one-axis struts call their line of action z whatever body
axis they join.  Couplers between cars: ``cpk{i}`` (spring) and ``cpc{i}`` (damper).
"""
from __future__ import annotations

import math

from cosim import schema
from cosim.errors import CosimError, shown
from cosim.vehicles.designs_002 import Design, Unit, parse_layout
from cosim.fmu_sources.cosim_kernel.creep import kalker_coefficients  # the FMUs' own kernel
from cosim.fmu_sources.cosim_kernel.network import NetworkForce

# --- 002 paper (Wang et al., connected multi-car train), Table 2 -----------------------------
T2 = {"m_c": 8041.3, "m_t": 350.26, "m_w": 1117.9, "I_cx": 31931.0, "I_cy": 386009.0, "I_cz": 357603.0,
      "I_tx": 118.0, "I_ty": 668.0, "I_tz": 784.0, "I_wx": 608.1, "I_wz": 608.1, "r0": 0.43, "a": 0.7175,
      "lambda": 0.05, "b1": 1.0, "b2": 1.29, "L1": 1.39, "h_T": 0.47, "h_S": 1.2,
      "K_px": 9e5, "K_py": 3.9e5, "K_pz": 4.32e5, "C_px": 1e4, "C_py": 1e4, "C_pz": 3e4,
      "K_sx": 4.5e3, "K_sy": 4.5e3, "K_sz": 4.5e5, "C_sx": 9e4, "C_sy": 1.8e3, "C_sz": 4e3,
      "K_w": 1e6, "f11": 2.212e6, "f12": 3120.0, "f22": 16.0, "f33": 2.563e6, "W": 3.2e4}
# not printed in the paper: half bogie-centre distance (Manchester benchmark) and half car length
LC_002, LE_002 = 9.5, 12.5
COUPLER_002 = {"K_by": 20e3, "h_k": 0.75, "C_by": 50e3, "h_c": 1.5}

SIDES = ("l", "r")
AXES = ("x", "y", "z")


def _strut(network: str, **values) -> dict:
    return {"fmu": "strut", "parameters": {"network": network, **values}}


def _connect(conns: list, a: str, b: str, text: str | None = None) -> None:
    c = {"from": a, "to": b}
    if text:
        c["description"] = text
    conns.append(c)


def _track_inputs(inputs: list, rail: str, offset: float) -> None:
    for port, col in (("irr.y", "y"), ("irr.z", "z"), ("irr.cl", "cl"), ("gauge", "gauge"),
                      ("curvature", "curvature"), ("V", "speed")):
        inputs.append({"to": f"{rail}.{port}", "column": col, "offset": round(offset, 6)})


def _suspend(inst: dict, conns: list, name: str, spec: dict, top: str, bottom: str) -> None:
    """One suspension point: a three-axis ``suspension`` instance (``spec`` is its instance), one-axis
    struts (``spec`` maps axes to them, each named ``name`` + axis), or both (the key ``"all"`` holds
    the three-axis instance, the axes their extra struts in parallel with it)."""
    if "fmu" in spec:
        spec = {"all": spec}
    for ax, strut in spec.items():
        if ax == "all":
            inst[name] = strut
            _connect(conns, top, f"{name}.top")
            _connect(conns, bottom, f"{name}.bottom")
            continue
        inst[f"{name}{ax}"] = strut
        _connect(conns, f"{top}.{ax}", f"{name}{ax}.top.z")
        _connect(conns, f"{bottom}.{ax}", f"{name}{ax}.bottom.z")


def _three_axis(per_axis: dict) -> dict:
    """A ``suspension`` instance from {axis: (network, {element: value})}; ``suspension_inerter``
    when a network can pass acceleration straight through (an inerter in a parallel branch, even
    at b = 0: a batch may set it)."""
    params, direct = {}, False
    for ax, (network, values) in per_axis.items():
        params[f"network_{ax}"] = network
        params.update({f"{k}_{ax}": v for k, v in values.items()})
        direct |= NetworkForce(network, {k: 1.0 if k.startswith("b") else v for k, v in values.items()}).uses_acceleration
    return {"fmu": "suspension_inerter" if direct else "suspension", "parameters": params}


def _car(inst: dict, conns: list, inputs: list, p: str, x0: float, geo: dict, bodies: dict, contact: dict,
         suspension) -> None:
    """Add one car (prefix ``p``, centre ``x0`` m ahead of the vehicle reference)."""
    inst[f"{p}body"] = {"fmu": "carbody", "description": "car body", "parameters": dict(bodies["body"])}
    inputs.append({"to": f"{p}body.ay_frame", "column": "ay_frame", "offset": round(x0, 6)})
    for i, sx in ((1, 1.0), (2, -1.0)):
        b = f"{p}bogie{i}"
        inst[b] = {"fmu": "bogie", "description": f"bogie {i}", "parameters": dict(bodies["bogie"])}
        inputs.append({"to": f"{b}.ay_frame", "column": "ay_frame", "offset": round(x0 + sx * geo["Lc"], 6)})
        for side in SIDES:
            _suspend(inst, conns, f"{p}s{i}{side}", suspension("s"), f"{p}body.s{i}{side}", f"{b}.s{side}")
        for k, wx in ((1, 1.0), (2, -1.0)):
            j = 2 * (i - 1) + k
            w, r = f"{p}ws{j}", f"{p}rail{j}"
            x = x0 + sx * geo["Lc"] + wx * geo["L1"]
            inst[w] = {"fmu": "wheelset", "description": f"wheelset {j}", "parameters": dict(bodies["wheelset"])}
            inst[r] = {"fmu": "rail_contact", "description": f"rail-wheel contact of wheelset {j}",
                       "parameters": dict(contact)}
            _connect(conns, f"{w}.cog", f"{r}.wheelset")
            _track_inputs(inputs, r, x)
            inputs.append({"to": f"{w}.ay_frame", "column": "ay_frame", "offset": round(x, 6)})
            for side in SIDES:
                _suspend(inst, conns, f"{p}p{j}{side}", suspension("p"), f"{b}.p{k}{side}", f"{w}.{side}")


def _log(prefixes) -> dict:
    pats = []
    for p in prefixes:
        pats += [f"{p}body.cog.*", f"{p}body.floor*.y.a", f"{p}body.floor*.z.a", f"{p}bogie*.cog.*",
                 f"{p}ws*.cog.*", f"{p}rail*.sumY", f"{p}rail*.Y_*", f"{p}rail*.Q_*", f"{p}rail*.Tgamma_*",
                 f"{p}rail*.y_rel"]
    return {"signals": pats, "decimation": 4}


# --- restrained wheelset ------------------------------------------------------------------------
def restrained_wheelset(speed: float = 60.0, kx: float = 4e5, ky: float = 2e5, cx: float = 0.0,
                        cy: float = 0.0) -> dict:
    """One wheelset on its contact, held to a fixed frame by lateral and longitudinal struts at ±b1."""
    inst = {"wheelset": {"fmu": "wheelset", "description": "002 wheelset (Table 2)",
                         "parameters": {"m": T2["m_w"], "Ixx": T2["I_wx"], "Izz": T2["I_wz"], "b1": 1.0}},
            "contact": {"fmu": "rail_contact", "description": "linear Kalker creep, 002 Table 2 coefficients",
                        "parameters": {"f11": T2["f11"], "f12": T2["f12"], "f22": T2["f22"], "f33": T2["f33"],
                                       "lambda": T2["lambda"], "r0": T2["r0"], "a": T2["a"], "W": T2["W"],
                                       "kz": T2["K_w"], "gravitational_stiffness": False,
                                       "gravitational_angular_stiffness": False, "spin": False}}}
    conns = [{"from": "wheelset.cog", "to": "contact.wheelset", "description": "wheelset motion to the contact, "
              "creep forces and moments back (axes y, z, roll, yaw)"}]
    for side in SIDES:
        inst[f"lat_{'left' if side == 'l' else 'right'}"] = {
            **_strut("S1", k=ky, c=cy), "description": f"lateral strut to the fixed frame, {side} axlebox"}
        inst[f"lon_{'left' if side == 'l' else 'right'}"] = {
            **_strut("S1", k=kx, c=cx), "description": f"longitudinal strut to the fixed frame, {side} axlebox"}
        conns.append({"from": f"wheelset.{side}.y", "to": f"lat_{'left' if side == 'l' else 'right'}.bottom.z"})
        conns.append({"from": f"wheelset.{side}.x", "to": f"lon_{'left' if side == 'l' else 'right'}.bottom.z"})
    inputs = []
    _track_inputs(inputs, "contact", 0.0)
    return {
        "description": ("A wheelset on its rail-wheel contact (002 Table 2 wheelset and creep coefficients), held "
                        "to a fixed frame by two lateral and two longitudinal struts (k || c) at the axleboxes "
                        "(±1 m). Gravitational stiffness and spin are off, so the equations are the classical "
                        "two-DOF hunting model; an initial lateral displacement (--set wheelset.y0=0.003) decays "
                        "below the critical speed and grows above it: cosim critical-speed finds it. The wheelset integrates "
                        "its creep damping and stiffness (the contact's impedance) in its own step, so trials down to "
                        "10 m/s stay stable at h = 1 ms whatever the creep coefficients."),
        "instances": inst, "connections": conns, "start_time": 0.0, "stop_time": 3.0, "step_size": 1e-3,
        "algorithm": {"name": "auto", "extrapolation": 2},
        "track": {"speed": speed, "inputs": inputs},
        "log": {"signals": ["wheelset.cog.*", "contact.*"], "decimation": 2},
    }


# --- the 002 car and trains ---------------------------------------------------------------------
def _mechatronic(unit: Unit, k: float) -> dict:
    extra = {n: v for n, v in (("b", unit.b), ("c", unit.c)) if v}  # the MS2-MS4 layouts' own elements
    return {"fmu": "mechatronic", "parameters": {"layout": unit.layout, "k": k, "c_m": unit.c_m, "b_m": unit.b_m,
                                                 **extra, "circuit1": unit.z_e}}


def _suspension_002(design: Design):
    """The suspension points of one level (``p`` or ``s``) for a design: a three-axis suspension
    with each axis's spring and network, and one-axis mechatronic struts where the design has them
    (all three axes mechatronic: one strut per axis, spring included, as in 002 Table 4's MS1)."""
    def network(loc: str, unit: Unit | None):
        K, C = T2[f"K_{loc}"], T2[f"C_{loc}"]
        if unit is None:
            return "S1", {"k": K, "c": C}
        if unit.mechatronic:
            return "S1", {"k": K, "c": 0.0}  # the unit's strut is in parallel, without the spring
        values = {"k": K, "c": unit.c} | ({"b": unit.b} if unit.layout != "S1" else {})
        return unit.layout, values

    def make(level: str) -> dict:
        units = {ax: design.units.get(f"{level}{ax}") for ax in AXES}
        mech = {ax: u for ax, u in units.items() if u is not None and u.mechatronic}
        if len(mech) == 3:
            return {ax: _mechatronic(u, T2[f"K_{level}{ax}"]) for ax, u in mech.items()}
        out = {"all": _three_axis({ax: network(f"{level}{ax}", u) for ax, u in units.items()})}
        out.update({ax: _mechatronic(u, 0.0) for ax, u in mech.items()})
        return out
    return make


def _extrapolation(design: Design, h: float) -> int:
    """Quadratic extrapolation of the coupling signals, unless a primary vertical damper without
    inertance ties the light bogie's roll (I_tx 118 kg·m²) to the wheelsets so hard that the
    quadratic's loop gain (7× the constant hold's, linear: 3×) breaks the coupling: when
    4·c_pz·b1²·h / (I_tx + 4·b_pz·b1²) > 3, with c the unit's damping at high frequency and b its
    inertance seen directly (an S3's inerter is in series: none), linear.  Measured at 2 ms: 2.0
    (Table 2) and 2.5 (Table 5's MS1) run with the quadratic; 3.4 (S3, c 50 kNs/m) and 6.8 (Table 4's
    S1, c_pz 100 kNs/m) diverge with it and run with the linear."""
    u = design.units.get("pz")
    if u is None:
        c, b = T2["C_pz"], 0.0
    elif u.mechatronic:
        c, b = u.c_m + u.c, u.b_m + u.b
    else:
        c, b = u.c, (u.b if u.layout == "S2" else 0.0)
    b1 = T2["b1"]
    return 1 if 4 * c * b1 * b1 * h / (T2["I_tx"] + 4 * b * b1 * b1) > 3 else 2


def _what(design: Design) -> str:
    """The design in words, for the orchestration's description."""
    named = {"S1": "S1 (spring || damper) at all six locations with the Table 2 defaults",
             "S2": "S2 (spring || damper || inerter) at all six locations with the Table 4 values",
             "MS1": "MS1 (spring || mechatronic unit, Z_e as a transfer function) at all six locations, Table 4"}
    if design.name in named:
        return named[design.name]
    at = ", ".join(f"{u.layout} at Q_{loc}" for loc, u in design.units.items())
    return f"design {design.name} ({design.source}: {at}; S1 with the Table 2 defaults elsewhere)"


MAX_CARS = 40  # cars of one train (23 FMU instances each)


def train_002(cars: int = 1, layout: "str | Design" = "S1", speed: float = 80.0, track: str | None = None,
              stop_time: float = 4.0, step_size: float = 2e-3, vertical_step: float = 0.0) -> dict:
    """The 002 paper's 31-DOF car (Table 2), ``cars`` of them joined by its lateral couplers, with
    the suspension design ``layout`` (a name or item list of :func:`designs_002.parse_layout`, or a
    :class:`Design`).  ``vertical_step`` [m]: instead of the track's vertical profile, every wheelset
    rises by that step at the start, all at once (the input of the paper's comfort index J1)."""
    design = layout if isinstance(layout, Design) else parse_layout(layout)
    if not isinstance(cars, int) or isinstance(cars, bool) or not 1 <= cars <= MAX_CARS:
        raise CosimError(f"--cars {shown(cars)}: expected a whole number of cars from 1 to {MAX_CARS} (23 FMU "
                         f"instances each; a system has at most 1000)")
    geo = {"Lc": LC_002, "L1": T2["L1"]}
    bodies = {"body": {"m": T2["m_c"], "Ixx": T2["I_cx"], "Iyy": T2["I_cy"], "Izz": T2["I_cz"], "Lc": LC_002,
                       "b2": T2["b2"], "hcs": T2["h_S"] - T2["h_T"], "Le": LE_002,
                       "hk": COUPLER_002["h_k"], "hc": COUPLER_002["h_c"]},
              "bogie": {"m": T2["m_t"], "Ixx": T2["I_tx"], "Iyy": T2["I_ty"], "Izz": T2["I_tz"], "L1": T2["L1"],
                        "b1": T2["b1"], "b2": T2["b2"], "hs": T2["h_T"], "hp": 0.0},
              "wheelset": {"m": T2["m_w"], "Ixx": T2["I_wx"], "Izz": T2["I_wz"], "b1": T2["b1"]}}
    contact = {k: T2[k] for k in ("f11", "f12", "f22", "f33", "lambda", "r0", "a", "W")}
    contact["kz"] = T2["K_w"]
    inst, conns, inputs = {}, [], []
    prefixes = [f"c{n + 1:02d}_" if cars > 1 else "" for n in range(cars)]
    for n, p in enumerate(prefixes):
        _car(inst, conns, inputs, p, -n * 2 * LE_002, geo, bodies, contact, _suspension_002(design))
    for n in range(cars - 1):
        a, b = prefixes[n], prefixes[n + 1]
        inst[f"cpk{n + 1}"] = {**_strut("k", k=COUPLER_002["K_by"]), "description": "coupler spring (002 Fig. 4)"}
        inst[f"cpc{n + 1}"] = {**_strut("c", c=COUPLER_002["C_by"]), "description": "coupler damper (002 Fig. 4)"}
        _connect(conns, f"{a}body.rear_k.y", f"cpk{n + 1}.top.z")
        _connect(conns, f"{b}body.front_k.y", f"cpk{n + 1}.bottom.z")
        _connect(conns, f"{a}body.rear_c.y", f"cpc{n + 1}.top.z")
        _connect(conns, f"{b}body.front_c.y", f"cpc{n + 1}.bottom.z")
    doc = (f"The 002 paper's 31-DOF car (car body, two bogies, four wheelsets; Table 2), {_what(design)}"
           + (f", {cars} cars joined by lateral couplers (K_by 20 kN/m at 0.75 m, C_by 50 kNs/m at 1.5 m)"
              if cars > 1 else "")
           + ". Not printed in the paper and taken here: bogie centres at ±9.5 m (Manchester benchmark), car "
             "length 25 m, bogie centre of gravity at axle height. cosim critical-speed finds the hunting speed "
             "from a lateral disturbance of the leading wheelset. Step 2 ms with impedance coupling (auto): the "
             "light bogie's roll damping (4·C_pz·b1²/I_tx ≈ 1000 1/s) and the inerters make plain explicit "
             "coupling unstable above 0.25 ms; the bodies integrate their attachments' damping and inertance "
             "in their own step. Against the monolithic model, 3 s after a lateral disturbance at 100 m/s, the "
             "wheelsets' lateral peaks agree within 1.5 % (0.4 % at 1 ms) and V_cr within 0.2 %.")
    orch = {"description": doc, "instances": inst, "connections": conns, "start_time": 0.0,
            "stop_time": stop_time, "step_size": step_size,
            "algorithm": {"name": "auto", "extrapolation": _extrapolation(design, step_size)},
            "track": {"speed": speed, "inputs": inputs}, "log": _log(prefixes)}
    if track:
        orch["track"]["file"] = track
    if vertical_step:
        _vertical_step(orch, vertical_step)
    return orch


def _vertical_step(orch: dict, height: float) -> None:
    """The rail under the leading wheelset's left wheel rises by ``height`` [m] at the start time
    (its contact's profile z = height/2 and cross-level = height, not the track's): the input of
    the 002 paper's J1, the H2 norm from one wheel's vertical profile to the car body's vertical
    velocity (``cosim review LOG --metric h2_step:body.cog.z.a@step=HEIGHT``)."""
    rail = next(i["to"].split(".")[0] for i in orch["track"]["inputs"] if i["to"].endswith(".irr.z"))
    orch["track"]["inputs"] = [i for i in orch["track"]["inputs"]
                               if i["to"] not in (f"{rail}.irr.z", f"{rail}.irr.cl")]
    orch["sources"] = {"step_z": {"to": f"{rail}.irr.z.x", "kind": "step", "value": height / 2, "at": 0.0},
                       "step_cl": {"to": f"{rail}.irr.cl.x", "kind": "step", "value": height, "at": 0.0}}
    orch["description"] += (f" Input: the rail under the leading wheelset's left wheel rises {1e3 * height:g} mm "
                            f"at t = 0 (the 002 paper's J1 = the H2 norm from one wheel's vertical profile to "
                            f"the car body's vertical velocity: metric h2_step of body.cog.z.a).")


# --- the 003 four-axle vehicle ------------------------------------------------------------------
# Manchester benchmark passenger vehicle (Iwnicki 1998, via reference-data.md) for the masses, the
# geometry and the suspension the 003 paper does not print; 003 Table 1/Table 2 for the trailing-arm bush.
# C_sx: longitudinal secondary damping 200 kNs/m per side standing for yaw dampers, which the benchmark
# lists none of; without them this vehicle hunts at 33.5 m/s with conicity 0.5 (its bush gives a
# primary yaw stiffness of 15 MN·m/rad, a quarter of the benchmark's).
MANCHESTER = {"m_w": 1813.0, "I_wx": 1120.0, "I_wz": 1120.0, "m_t": 2615.0, "I_tx": 1722.0, "I_ty": 1476.0,
              "I_tz": 3067.0, "m_c": 32000.0, "I_cx": 56800.0, "I_cy": 1.97e6, "I_cz": 1.97e6,
              "K_pz": 1.22e6, "C_pz": 4e3, "K_sz": 430e3, "C_sz": 20e3, "K_sy": 160e3, "C_sy": 32e3,
              "K_sx": 160e3, "C_sx": 200e3, "r0": 0.46, "b": 1.0, "L1": 1.28, "Lc": 9.5, "h_body": 1.8, "h_bogie": 0.6,
              "h_sec": 0.8275, "h_prim": 0.46}
BUSH_003 = {"k_by": 1.75e6, "K_sy": 0.5e6, "k_bx": 7.0e6, "c_bx": 7e3, "k_cx": 14e6, "K_sx": 0.5e6}
# 003 Table 2: lateral k1y, k2y [N/m], c_by [Ns/m], b_by [kg], PYS [N·m/rad] -> k_bx = PYS/(2a²) − K_sx
LAYOUTS_003 = {"S1": (3.50e6, None, 1.75e3, None, 15.00e6), "S1_a": (3.38e6, None, 1.93e3, None, 14.72e6),
               "S1_b": (10.0e6, None, 50.0e3, None, 11.92e6), "S2": (4.17e6, None, 38.45e3, 3905.63, 7.99e6),
               "S3": (9.09e6, None, 50.0e3, 6829.94, 8.83e6), "S4": (9.24e6, 10.0e6, 50.0e3, 2550.0, 7.99e6)}
# the paper's Fig. 5 is not in the text; assumed topologies of the 1k1c1b layouts (k = k_by + K_sy static)
NETWORKS_003 = {"S1": "k || (k2 + c)", "S1_a": "k || (k2 + c)", "S1_b": "k || (k2 + c)",
                "S2": "k || (k2 + (c || b))", "S3": "k || (k2 + c + b)", "S4": "k || (k2 + (b || (k3 + c)))"}
G_STEEL, E_STEEL, NU_STEEL = 8.0e10, 2.1e11, 0.3


def hertz_ab(wheel_load: float, wheel_radius: float, rail_radius: float = 0.3) -> float:
    """Product ab [m²] of the contact ellipse's semi-axes, taking a circular contact of the
    equivalent radius 1/(2·sqrt(A·B)) (Hertz, steel on steel)."""
    A, B = 1.0 / (2 * wheel_radius), 1.0 / (2 * rail_radius)
    r_e = 1.0 / (2.0 * math.sqrt(A * B))
    e_star = E_STEEL / (2 * (1 - NU_STEEL ** 2))
    c = (3 * wheel_load * r_e / (4 * e_star)) ** (1.0 / 3.0)
    return c * c


def four_axle_003(layout: str = "S1", conicity: float = 0.5, speed: float = 33.5, track: str | None = None,
                  stop_time: float | None = None, step_size: float = 1e-3) -> dict:
    """The 003 paper's four-axle passenger vehicle with primary lateral layout ``layout``."""
    if layout not in LAYOUTS_003:
        raise CosimError(f"--layout {layout!r}: expected one of {', '.join(LAYOUTS_003)}")
    M = MANCHESTER
    k1y, k2y, c_by, b_by, pys = LAYOUTS_003[layout]
    k_bx = pys / (2 * M["b"] ** 2) - BUSH_003["K_sx"]
    W = (M["m_c"] / 4 + M["m_t"] / 2 + M["m_w"]) * 9.81
    f11, f12, f22, f33 = kalker_coefficients(G_STEEL, hertz_ab(W / 2, M["r0"]))
    contact = {"f11": f11, "f12": f12, "f22": f22, "f33": f33, "lambda": conicity, "r0": M["r0"], "a": 0.75,
               "W": W, "kz": 5e7, "cz": 2e4}
    geo = {"Lc": M["Lc"], "L1": M["L1"]}
    bodies = {"body": {"m": M["m_c"], "Ixx": M["I_cx"], "Iyy": M["I_cy"], "Izz": M["I_cz"], "Lc": M["Lc"],
                       "b2": M["b"], "hcs": M["h_body"] - M["h_sec"], "Le": 11.5, "hf": 1.1 - M["h_body"]},
              "bogie": {"m": M["m_t"], "Ixx": M["I_tx"], "Iyy": M["I_ty"], "Izz": M["I_tz"], "L1": M["L1"],
                        "b1": M["b"], "b2": M["b"], "hs": M["h_sec"] - M["h_bogie"],
                        "hp": M["h_prim"] - M["h_bogie"]},
              "wheelset": {"m": M["m_w"], "Ixx": M["I_wx"], "Izz": M["I_wz"], "b1": M["b"]}}
    lateral = {"k": BUSH_003["k_by"] + BUSH_003["K_sy"], "k2": k1y, "c": c_by}
    if b_by is not None:
        lateral["b"] = b_by
    if k2y is not None:
        lateral["k3"] = k2y

    def suspension(level: str) -> dict:
        if level == "p":
            return _three_axis({"x": ("k || (k2 + c)", {"k": k_bx + BUSH_003["K_sx"], "k2": BUSH_003["k_cx"],
                                                        "c": BUSH_003["c_bx"]}),
                                "y": (NETWORKS_003[layout], lateral),
                                "z": ("S1", {"k": M["K_pz"], "c": M["C_pz"]})})
        return _three_axis({"x": ("S1", {"k": M["K_sx"], "c": M["C_sx"]}), "y": ("S1", {"k": M["K_sy"], "c": M["C_sy"]}),
                            "z": ("S1", {"k": M["K_sz"], "c": M["C_sz"]})})

    inst, conns, inputs = {}, [], []
    _car(inst, conns, inputs, "", 0.0, geo, bodies, contact, suspension)
    length = 5000.0
    doc = (f"The 003 paper's four-axle passenger vehicle with primary lateral layout {layout} "
           f"({NETWORKS_003[layout]}, Table 2: k1y {k1y / 1e6:g} MN/m, c_by {c_by / 1e3:g} kNs/m"
           + (f", b_by {b_by:g} kg" if b_by else "") + (f", k2y {k2y / 1e6:g} MN/m" if k2y else "")
           + f"; primary yaw stiffness {pys / 1e6:g} MN·m/rad, so k_bx = {k_bx / 1e6:.3f} MN/m), conicity "
           f"{conicity:g}, {speed:g} m/s. The paper gives only the trailing-arm bush; masses, geometry and the "
           "rest of the suspension are the Manchester benchmark vehicle's (Iwnicki 1998), plus yaw dampers "
           "(200 kNs/m per side, longitudinal secondary). The Fig. 5 topologies "
           "of S2–S4 are not in the text and are assumed. Ride comfort is the RMS lateral acceleration at the "
           "floor above each bogie (body.floor1.y.a, body.floor2.y.a).")
    orch = {"description": doc, "instances": inst, "connections": conns, "start_time": 0.0,
            "stop_time": stop_time if stop_time is not None else round((length - 40.0) / speed, 3),
            "step_size": step_size, "algorithm": {"name": "auto", "extrapolation": 2},
            "track": {"speed": speed, "start_distance": 20.0, "run_length": length - 40.0, "inputs": inputs},
            "log": _log([""])}
    if stop_time is not None:
        del orch["track"]["run_length"]
    if track:
        orch["track"]["file"] = track
    # S2-S4 put a spring k2 in series with the inerter: no acceleration passes straight through, so
    # no algebraic loop (the element integrates its inner states exactly)
    return orch


def four_axle_batch() -> dict:
    """The 003 study as a ``cosim batch`` file: layouts S1, S1_b, S2, S3, S4 × conicity × speed."""
    cases = []
    for layout in ("S1", "S1_b", "S2", "S3", "S4"):
        sus = four_axle_003(layout)["instances"]["p1l"]["parameters"]
        keys = ["network_y", "k_y", "k2_y", "k3_y", "c_y", "b_y", "k_x"]
        pys = 2 * MANCHESTER["b"] ** 2 * sus["k_x"]
        cases.append({"name": layout, "description": f"primary yaw stiffness {pys / 1e6:.2f} MN·m/rad",
                      "set": {f"p[1-4][lr].{k}": sus.get(k, 0.0) for k in keys}})
    return {
        "description": ("The 003 paper's study: the four-axle vehicle with primary lateral layouts S1 (default), "
                        "S1_b, S2, S3 and S4 (Table 2) × conicity 0.1, 0.3, 0.5 × speed 11.2, 22.4, 33.5 m/s on "
                        "the 5 km track. The summary gives RMS carbody lateral acceleration at the floor above "
                        "each bogie and their mean (rms_floor_lateral, the paper's ride comfort measure), in the "
                        "*_rel columns relative to the default layout S1 in the same case, "
                        "and each layout's primary yaw stiffness (column primary_yaw_stiffness, "
                        "PYS = 2·b1²·k_x [N·m/rad], b1 = 1 m). 45 runs of 148–443 s simulated each at "
                        "h = 1 ms with impedance coupling (auto): the wheelsets integrate the creep damping, "
                        "stiff at 11.2 m/s, in their own step. Run with: cosim batch "
                        "orchestrations/batch_four_axle.json"),
        "orchestration": "four_axle_S1.json",
        "set": {"step_size": 1e-3},
        "cases": cases,
        "grid": {"rail[1-4].lambda": [0.1, 0.3, 0.5], "track.speed": [11.2, 22.4, 33.5]},
        "reference": "S1",
        "metrics": [{"name": "rms_floor1_lateral", "fn": "rms", "signal": "body.floor1.y.a", "window": [5.0, None]},
                    {"name": "rms_floor2_lateral", "fn": "rms", "signal": "body.floor2.y.a", "window": [5.0, None]},
                    {"name": "rms_floor_lateral", "fn": "mean_rms", "signal": ["body.floor1.y.a", "body.floor2.y.a"],
                     "window": [5.0, None]}],
        "log": "metrics",
        "derived": {"primary_yaw_stiffness": "2 * bogie1.b1**2 * p1l.k_x"},
    }


def four_axle_optimize(layout: str = "S2") -> dict:
    """The 003 optimisation as a ``cosim optimize`` file: the smallest primary yaw stiffness of an
    inertance-integrated layout with the mean RMS floor lateral acceleration at most 110 % of the
    default S1 vehicle's in each conicity × speed case (100 % at 33.5 m/s with conicity 0.3 and 0.5)."""
    batch = four_axle_batch()
    sus = four_axle_003(layout)["instances"]["p1l"]["parameters"]
    conditions = []
    for lam in (0.1, 0.3, 0.5):
        for v in (11.2, 22.4, 33.5):
            c = {"name": f"conicity {lam} at {v} m/s", "set": {"rail[1-4].lambda": lam, "track.speed": v}}
            if v == 33.5 and lam >= 0.3:
                c["bounds"] = {"rms_floor_lateral": {"max_relative": 1.0}}
            conditions.append(c)
    return {
        "description": (f"The 003 paper's optimisation (Section 3.1) for layout {layout} "
                        f"({NETWORKS_003[layout]}): minimise the primary yaw stiffness PYS = 2·b1²·k_x over the "
                        "layout's lateral parameters and k_x, with the mean RMS carbody lateral acceleration at "
                        "floor level above the bogies at most 110 % of the default S1 vehicle's in each of the "
                        "nine conicity × speed cases, and at most 100 % at 33.5 m/s with conicity 0.3 and 0.5, "
                        "on the 5 km track. The paper's optimum for this layout has PYS "
                        f"{LAYOUTS_003[layout][4] / 1e6:.2f} MN·m/rad (Table 2). Each design is nine runs of "
                        "148–443 s simulated, about 40 CPU-minutes, so a generation of 32 designs wants a Dask "
                        "cluster (cosim optimize ... --scheduler tcp://HOST:8786). Run with: cosim optimize "
                        f"orchestrations/optimize_four_axle_{layout}.json"),
        "orchestration": batch["orchestration"],
        "set": batch["set"],
        "design_set": {"p[1-4][lr].network_y": NETWORKS_003[layout], "p[1-4][lr].k_y": sus["k_y"],
                       "p[1-4][lr].k3_y": sus.get("k3_y", 0.0)},
        "parameters": {"p[1-4][lr].k2_y": [1.0e6, 20.0e6], "p[1-4][lr].c_y": [1.0e3, 100.0e3],
                       "p[1-4][lr].b_y": [0.0, 10.0e3], "p[1-4][lr].k_x": [0.5e6, 7.5e6]},
        "objective": {"name": "primary_yaw_stiffness", "expr": batch["derived"]["primary_yaw_stiffness"]},
        "constraints": [dict(next(m for m in batch["metrics"] if m["name"] == "rms_floor_lateral"),
                             max_relative=1.1)],
        "conditions": conditions,
        "optimizer": {"maxiter": 30, "popsize": 8, "seed": 1, "tol": 0.001},
    }


# --- a vehicle named in a study file ---------------------------------------------------------------
GENERATORS = {"train": (train_002, {"cars", "layout", "speed", "stop_time", "step_size", "track"}),
              "four-axle": (four_axle_003, {"layout", "conicity", "speed", "track"}),
              "restrained-wheelset": (restrained_wheelset, {"speed"})}


def generate(spec, where: str) -> dict:
    """The orchestration ``cosim vehicle KIND …`` writes, from ``{"kind": KIND, option: value, …}``
    (options as the function's keywords, e.g. ``{"kind": "train", "cars": 12, "layout": "S2-T5"}``)."""
    if not isinstance(spec, dict) or spec.get("kind") not in GENERATORS:
        raise CosimError(f"{where}: expected {{\"kind\": {' | '.join(map(repr, GENERATORS))}, …}}, got {spec!r}")
    fn, allowed = GENERATORS[spec["kind"]]
    extra = set(spec) - allowed - {"kind"}
    if extra:
        raise CosimError(schema.unknown_keys(f"{where} ({spec['kind']})", extra, allowed))
    try:
        return fn(**{k: v for k, v in spec.items() if k != "kind"})
    except CosimError as e:
        raise CosimError(f"{where}: {e}") from None
    except TypeError as e:
        raise CosimError(f"{where}: {e}") from None
