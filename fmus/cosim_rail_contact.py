"""Rail–wheel contact of one wheelset: linear creep, conicity, gravitational stiffness.

Terminal ``wheelset`` with axes y, z, roll, yaw (connect it to the wheelset's
``cog`` port): inputs ``.x/.v`` [m, m/s or rad, rad/s], outputs ``.F`` [N or
N·m], the force/moment of both rails on the wheelset.  Other inputs: forward
speed ``V`` [m/s]; track irregularities at this wheelset's own distance (the
orchestration's track feeds them): ports ``irr.y`` (lateral alignment),
``irr.z`` (vertical profile), ``irr.cl`` (cross-level, left rail minus right
[m]), each ``.x/.v``; ``gauge`` (gauge widening [m]) and ``curvature`` [1/m]
(positive for a curve to the left).

Per wheel (s = +1 left at y = +a, −1 right), with y_r = y − y_alignment:

    ξx = −s·(a·ψ'/V + λ·y_r/r0 − a·κ),   ξy = y_r'/V − ψ,   φ = ψ'/V

(the contact-angle part of the spin cancels between the wheels and is left
out); creep forces from ``cosim_kernel.creep`` (002 names f11 lateral, f12
lateral/spin, f22 spin, f33 longitudinal; ``spin`` = false drops f12 and f22).
Then, on the wheelset,

    F_y = Ty_l + Ty_r − K_gy·y_r − flange,      K_gy = W·λ/a   (gravitational stiffness)
    M_z = a·(Tx_r − Tx_l) + Mz_l + Mz_r + W·λ·a·ψ   (gravitational angular stiffness)

each gravitational term switchable.  Vertically each wheel has a contact spring
``kz`` [N/m] and damper ``cz`` on the rail's height (profile ± cross-level/2);
a wheel whose load W/2 + ΔQ would turn negative lifts off.  Options: creep
saturation (``saturation`` = "johnson-vermeulen", friction ``mu``, normal load
Q of each wheel) and a flange contact (``flange`` = true: a spring
``k_flange`` beyond the clearance ``flange_gap`` + gauge/2).

Impedance at the wheelset (outputs ``wheelset.<ax>.K/.C`` and the cross terms
``wheelset.<ax>.K_<ax2>``, ``.C_<ax2>`` over y, z, roll, yaw): the local derivatives of
the forces and moments above with respect to the wheelset's motion — creep damping
2·f11/V and 2·a²·f33/V, the creep stiffness couplings −2·f11 (y on yaw) and
2·a·f33·λ/r0 (yaw on y), the gravitational stiffnesses, the spin terms, the flange
spring while in contact, the vertical springs of the wheels that carry at least 10 %
of their static load (a wheel near lift-off may leave the rail within the step); with
saturation, through the saturation law's local slope (its dependence on the wheel
load left out).

Outputs besides the forces: creepages, creep forces, wear number
Tγ = |Tx·ξx| + |Ty·ξy| [N] per wheel, lateral force Y of the rail on each
wheel and ΣY per axle [N], wheel loads Q [N].  Defaults: the 002 paper's
Table 2 (f11 2.212e6 N, f12 3120, f22 16, f33 2.563e6 N, λ 0.05, r0 0.43 m,
a 0.7175 m, W 3.2e4 N, K_w 1e6 N/m).
"""
import numpy as np

from cosim_kernel import creep
from cosim_kernel.slave import PortSlave

AXES = ("y", "z", "roll", "yaw")
FIRM = 0.1  # a wheel reports its vertical contact impedance while its load is above this share of W/2
KIN = tuple(f"wheelset.{ax}.{q}" for ax in AXES for q in ("x", "v"))
TRACK = ("irr.y.x", "irr.y.v", "irr.z.x", "irr.z.v", "irr.cl.x", "irr.cl.v", "gauge", "curvature")
INPUTS = KIN + ("V",) + TRACK


class CosimRailContact(PortSlave):
    author = "cosim"
    description = "Rail-wheel contact of one wheelset: linear Kalker creep, conicity, gravitational stiffness"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        P = self.parameter
        P("f11", 2.212e6, "lateral creep coefficient (002 naming)", "N")
        P("f12", 3120.0, "lateral/spin creep coefficient", "N.m")
        P("f22", 16.0, "spin creep coefficient", "N.m2")
        P("f33", 2.563e6, "longitudinal creep coefficient", "N")
        P("lambda", 0.05, "conicity", "1")
        P("r0", 0.43, "nominal rolling radius", "m")
        P("a", 0.7175, "half distance between the contact points", "m")
        P("W", 3.2e4, "axle load", "N")
        P("spin", True, "include the spin creep terms f12, f22")
        P("gravitational_stiffness", True, "lateral gravitational stiffness W·λ/a")
        P("gravitational_angular_stiffness", True, "yaw gravitational stiffness −W·λ·a")
        P("kz", 1.0e6, "vertical contact stiffness per wheel", "N/m")
        P("cz", 0.0, "vertical contact damping per wheel", "N.s/m")
        P("saturation", "none", "none | johnson-vermeulen")
        P("mu", 0.32, "friction coefficient (saturation)", "1")
        P("flange", False, "flange contact on")
        P("flange_gap", 0.008, "flange clearance each side", "m")
        P("k_flange", 1.5e7, "flange contact stiffness", "N/m")
        P("V_min", 0.1, "creepages use max(V, V_min)", "m/s")
        self.limits(("f11", "f12", "f22", "f33", "lambda", "kz", "cz", "mu", "flange_gap", "k_flange"), min=0.0)
        self.limits(("r0", "a", "W", "V_min"), min=0.0, strict=True)
        for name in KIN:
            angle = name.split(".")[1] in ("roll", "yaw")
            unit = ("rad" if angle else "m") + ("/s" if name.endswith(".v") else "")
            self.input(name, 0.0, "wheelset motion", unit)
        self.input("V", 10.0, "forward speed", "m/s")
        for name in TRACK:
            unit = {"gauge": "m", "curvature": "1/m"}.get(name, "m/s" if name.endswith(".v") else "m")
            self.input(name, 0.0, "track irregularity / geometry at this wheelset", unit)
        self._cache = None
        self._imp = self._imp_key = self._imp_last = self._imp_vec = None
        outs = {
            "wheelset.y.F": ("Fy", "lateral force on the wheelset", "N"),
            "wheelset.z.F": ("Fz", "vertical force on the wheelset (about static)", "N"),
            "wheelset.roll.F": ("Mx", "roll moment on the wheelset", "N.m"),
            "wheelset.yaw.F": ("Mz", "yaw moment on the wheelset", "N.m"),
            "xi_x_l": ("xi_x_l", "longitudinal creepage, left", "1"),
            "xi_x_r": ("xi_x_r", "longitudinal creepage, right", "1"),
            "xi_y": ("xi_y", "lateral creepage", "1"),
            "phi": ("phi", "spin creepage", "1/m"),
            "Tx_l": ("Tx_l", "longitudinal creep force, left", "N"),
            "Tx_r": ("Tx_r", "longitudinal creep force, right", "N"),
            "Ty_l": ("Ty_l", "lateral creep force, left", "N"),
            "Ty_r": ("Ty_r", "lateral creep force, right", "N"),
            "Tgamma_l": ("Tg_l", "wear number T·gamma, left", "N"),
            "Tgamma_r": ("Tg_r", "wear number T·gamma, right", "N"),
            "Y_l": ("Y_l", "lateral force of the rail on the left wheel", "N"),
            "Y_r": ("Y_r", "lateral force of the rail on the right wheel", "N"),
            "sumY": ("Fy", "sum of the lateral wheel forces on the axle", "N"),
            "Q_l": ("Q_l", "vertical wheel load, left", "N"),
            "Q_r": ("Q_r", "vertical wheel load, right", "N"),
            "y_rel": ("y_r", "wheelset lateral displacement relative to the track", "m"),
        }
        self._out_keys = [key for key, _, _ in outs.values()]
        self._out_vec = None
        for k, (name, (key, text, unit)) in enumerate(outs.items()):
            self.array_output(name, self.output_vector, k, INPUTS, text, unit)
        pairs = [("y", "yaw"), ("yaw", "y"), ("z", "roll"), ("roll", "z")]  # the couplings creep and wheels make
        self._imp_entries = self.impedance_entries(AXES, pairs, "KC")
        self.impedance_outputs("wheelset", AXES, self.impedance_vector, INPUTS, pairs, kinds="KC")
        self.initialise()

    def initialise(self):
        if self.p["saturation"] not in ("none", "johnson-vermeulen"):
            raise ValueError(f"saturation must be 'none' or 'johnson-vermeulen', got {self.p['saturation']!r}")
        for name in ("r0", "a", "W"):
            if not self.p[name] > 0.0:
                raise ValueError(f"{name} must be > 0, got {self.p[name]}")
        self._cache = None
        self._imp = None

    def set_real(self, vrs, values):
        super().set_real(vrs, values)
        self._cache = None
        self._imp = None

    def output_vector(self) -> np.ndarray:
        """The outputs' values in their order, built once per set of inputs."""
        vals = self.values()
        if self._out_vec is None or self._out_vec[0] is not vals:
            self._out_vec = (vals, np.array([vals[k] for k in self._out_keys]))
        return self._out_vec[1]

    def impedance_vector(self) -> np.ndarray:
        """The impedance outputs' values, in their order."""
        if self._imp_vec is None or self._imp_vec[0] is not self.impedance_table():
            table = self.impedance_table()
            self._imp_vec = (table, np.array([table.get(e, 0.0) for e in self._imp_entries]))
        return self._imp_vec[1]

    def impedance_table(self) -> dict:
        """{(kind, force axis, motion axis): value}: K = −∂F/∂x, C = −∂F/∂v at the current inputs
        (without saturation a function of the speed and of which contacts are closed only)."""
        if self._imp is None:
            u, p, vals = self.u, self.p, self.values()
            key = None
            if p["saturation"] == "none":
                flange = p["flange"] and abs(vals["y_r"]) > p["flange_gap"] + u["gauge"] / 2
                firm = FIRM * p["W"] / 2
                key = (u["V"], flange, vals["Q_l"] > firm, vals["Q_r"] > firm)
            if key is None or key != self._imp_key:
                self._imp_last, self._imp_key = self._impedance(), key
            self._imp = self._imp_last
        return self._imp

    def _impedance(self) -> dict:
        u, p, vals = self.u, self.p, self.values()
        V = max(u["V"], p["V_min"])
        lam, r0, a, W = p["lambda"], p["r0"], p["a"], p["W"]
        f11, f33 = p["f11"], p["f33"]
        f12, f22 = (p["f12"], p["f22"]) if p["spin"] else (0.0, 0.0)
        # creepages' derivatives over (y, ψ, y', ψ'): ξx_l, ξx_r = −ξx_l, ξy, φ
        dxl = np.array([-lam / r0, 0.0, 0.0, -a / V])
        dxy = np.array([0.0, -1.0, 1.0 / V, 0.0])
        dphi = np.array([0.0, 0.0, 0.0, 1.0 / V])
        dFy, dMz = np.zeros(4), np.zeros(4)
        for s, dxx in ((1.0, dxl), (-1.0, -dxl)):
            dT = np.array([-f33 * dxx, -f11 * dxy - f12 * dphi])  # d(Tx, Ty) / d(y, ψ, y', ψ')
            if p["saturation"] == "johnson-vermeulen":
                dT = self._saturation_slope("l" if s > 0 else "r", vals) @ dT
            dFy += dT[1]
            dMz += -s * a * dT[0] + (f12 * dxy - f22 * dphi)
        if p["gravitational_stiffness"]:
            dFy[0] -= W * lam / a
        if p["gravitational_angular_stiffness"]:
            dMz[1] += W * lam * a
        if p["flange"] and abs(vals["y_r"]) > p["flange_gap"] + u["gauge"] / 2:
            dFy[0] -= p["k_flange"]
        out = {}
        for ax, row in (("y", dFy), ("yaw", dMz)):
            for q, cols in (("K", (0, 1)), ("C", (2, 3))):
                out[(q, ax, "y")], out[(q, ax, "yaw")] = -row[cols[0]], -row[cols[1]]
        firm = FIRM * W / 2  # a wheel near lift-off may leave the rail within the step: its spring stays explicit
        for q, g in (("K", p["kz"]), ("C", p["cz"])):
            on = [g if vals[f"Q_{side}"] > firm else 0.0 for side in ("l", "r")]
            out[(q, "z", "z")] = on[0] + on[1]
            out[(q, "z", "roll")] = out[(q, "roll", "z")] = a * (on[0] - on[1])
            out[(q, "roll", "roll")] = a * a * (on[0] + on[1])
        return out

    def _saturation_slope(self, side: str, vals) -> np.ndarray:
        """2×2 Jacobian of the saturated (Tx, Ty) over the linear (Tx, Ty) of one wheel, by differences."""
        p = self.p
        f11, f33 = p["f11"], p["f33"]
        f12 = p["f12"] if p["spin"] else 0.0
        xx, xy, phi = vals[f"xi_x_{side}"], vals["xi_y"], vals["phi"]
        tx, ty = -f33 * xx, -f11 * xy - f12 * phi
        Q = vals[f"Q_{side}"]
        base = np.array(creep.johnson_vermeulen(tx, ty, p["mu"], Q))
        J = np.empty((2, 2))
        for k in range(2):
            e = 1e-6 * max(abs(tx), abs(ty), 1.0)
            d = (tx + e, ty) if k == 0 else (tx, ty + e)
            J[:, k] = (np.array(creep.johnson_vermeulen(d[0], d[1], p["mu"], Q)) - base) / e
        return J

    def values(self) -> dict:
        if self._cache is not None:
            return self._cache
        u, p = self.u, self.p
        V = max(u["V"], p["V_min"])
        lam, r0, a, W = p["lambda"], p["r0"], p["a"], p["W"]
        f11, f33 = p["f11"], p["f33"]
        f12, f22 = (p["f12"], p["f22"]) if p["spin"] else (0.0, 0.0)
        y_r = u["wheelset.y.x"] - u["irr.y.x"]
        yd_r = u["wheelset.y.v"] - u["irr.y.v"]
        psi, psid = u["wheelset.yaw.x"], u["wheelset.yaw.v"]
        kappa = u["curvature"]
        xl = -(a * psid / V + lam * y_r / r0 - a * kappa)
        xr = -xl
        xy = yd_r / V - psi
        phi = psid / V
        # vertical: wheel-rail compression on each side
        z, zd = u["wheelset.z.x"], u["wheelset.z.v"]
        ro, rod = u["wheelset.roll.x"], u["wheelset.roll.v"]
        zt, ztd, cl, cld = u["irr.z.x"], u["irr.z.v"], u["irr.cl.x"], u["irr.cl.v"]
        dq = []
        for s in (1.0, -1.0):
            comp = (zt + s * cl / 2) - (z + s * a * ro)
            compd = (ztd + s * cld / 2) - (zd + s * a * rod)
            dq.append(max(p["kz"] * comp + p["cz"] * compd, -W / 2))
        Q_l, Q_r = W / 2 + dq[0], W / 2 + dq[1]
        txl, tyl, mzl = creep.linear_forces(f11, f12, f22, f33, xl, xy, phi)
        txr, tyr, mzr = creep.linear_forces(f11, f12, f22, f33, xr, xy, phi)
        if p["saturation"] == "johnson-vermeulen":
            txl, tyl = creep.johnson_vermeulen(txl, tyl, p["mu"], Q_l)
            txr, tyr = creep.johnson_vermeulen(txr, tyr, p["mu"], Q_r)
        kgy = W * lam / a if p["gravitational_stiffness"] else 0.0
        kgpsi = W * lam * a if p["gravitational_angular_stiffness"] else 0.0
        fl_l = fl_r = 0.0
        if p["flange"]:
            gap = p["flange_gap"] + u["gauge"] / 2
            if y_r > gap:
                fl_l = -p["k_flange"] * (y_r - gap)
            elif y_r < -gap:
                fl_r = -p["k_flange"] * (y_r + gap)
        Y_l = tyl - kgy * y_r / 2 + fl_l
        Y_r = tyr - kgy * y_r / 2 + fl_r
        self._cache = {
            "Fy": Y_l + Y_r,
            "Fz": dq[0] + dq[1],
            "Mx": a * (dq[0] - dq[1]),
            "Mz": a * (txr - txl) + mzl + mzr + kgpsi * psi,
            "xi_x_l": xl, "xi_x_r": xr, "xi_y": xy, "phi": phi,
            "Tx_l": txl, "Tx_r": txr, "Ty_l": tyl, "Ty_r": tyr,
            "Tg_l": abs(txl * xl) + abs(tyl * xy), "Tg_r": abs(txr * xr) + abs(tyr * xy),
            "Y_l": Y_l, "Y_r": Y_r, "Q_l": Q_l, "Q_r": Q_r, "y_r": y_r,
        }
        return self._cache

    def do_step(self, current_time, step_size):
        self.time = current_time + step_size
        return True

    def restore_internal_state(self, s):
        self._cache = None
        self._imp = None
