"""Mechatronic strut: ball-screw inerter b_m, damping c_m and a permanent-magnet machine whose
terminals see a swappable electrical circuit Z_e, in the 002 paper's layouts MS1-MS4.

The mechatronic unit (002 paper, eq. 1): Y_ms(s) = b_m s + c_m + K_m / (R_a + s L_a + Z_e(s)).
``layout`` (002 Fig. 3 d-g, F/v with the parallel spring k):

* ``MS1``: k/s + Y_ms
* ``MS2``: k/s + b s + c·Y_ms / (c + Y_ms)       (damper c in series with the unit)
* ``MS3``: k/s + c + b s·Y_ms / (b s + Y_ms)     (inerter b in series with the unit)
* ``MS4``: k/s + (b s + c)·Y_ms / (b s + c + Y_ms)

Terminals ``top`` and ``bottom`` on axis z as for the passive strut (extension
δ = x_top − x_bottom, ``force`` tension-positive, the top body feels −force).  K_m is split
into equal EMF and force constants K = sqrt(K_m): back-EMF e = K·v_unit [V], force K·i [N].

Circuits ``circuit1`` … ``circuit3`` (strings, see cosim_kernel.circuit.parse): a netlist
``EXPR; NAME=VALUE, …`` of R…, L…, C… (``+`` series, ``||`` parallel), ``tf: n… / d…``, ``open``
or ``short``.  The active one is the input ``circuit`` (1, 2, 3), or, when ``schedule`` is
given (``"SPEED:INDEX, …"``, e.g. ``"0:1, 30:2"`` [m/s]), the entry with the largest speed not
above the input ``speed``.  Switches take effect at the next step; the new circuit starts
from the same machine current and, for elements of the same name, the same inductor
currents and capacitor voltages; new elements start empty, and energy left in departing
elements counts as dissipated.

``nonlinear`` = true (MS1 only) adds the 002 paper's Fig. 8 effects with its identified
values as defaults: screw elasticity ``k_s``, ``c_s`` with backlash ``epsilon`` (a dead zone
of ±epsilon) between the terminal and the screw, and Stribeck–Tustin friction on the screw,
f(v) = F_s (α + (1 − α) e^(−|v|/v_s)) sgn(v) + F_v v, with sgn smoothed as tanh(v / (v_s/100)).
The screw is then its own degree of freedom, integrated with RK4 sub-steps; the electrical
states are always integrated exactly (matrix exponential) for the EMF linear over a
(sub-)step.

Impedance outputs ``<t>.z.K/.C/.B`` (the same at both terminals; see
cosim_kernel.impedance): of the whole strut's admittance with the active circuit, its
direct terms and the electrical modes that settle within a step (K_m/R_a-like
damping when L_a/R_a is shorter than the step); in the nonlinear model k, the
screw link's k_s and c_s while engaged, and the parallel b and c.

Outputs besides the forces: ``current`` [A], ``voltage`` [V] across Z_e, ``power`` [W]
(e·i), ``work`` [J] done on the strut, ``energy_stored`` and ``energy_dissipated`` [J] (all of it;
``circuit_energy_dissipated`` the part in R_a and Z_e)
(for a transfer-function circuit Z_e's storage comes from the positive-real lemma; see
cosim_kernel.circuit), ``active_circuit``.
"""
import numpy as np

from cosim_kernel import circuit as cc
from cosim_kernel import impedance as imp
from cosim_kernel import network as net
from cosim_kernel.integrators import rk4_second_order, substeps
from cosim_kernel.slave import PortSlave

TERMINALS = ("top", "bottom")
KINEMATIC = tuple(f"{t}.z.{q}" for t in TERMINALS for q in "xva")
N_CIRCUITS = 3
MAX_SCHEDULE = 1000  # items of a speed schedule (each is scanned at every step)
# series part (inertance, damping) and parallel part of each layout, from b and c
LAYOUTS = {"MS1": ((0, 0), (1, 1)), "MS2": ((0, 1), (1, 0)), "MS3": ((1, 0), (0, 1)), "MS4": ((1, 1), (0, 0))}


class CosimMechatronic(PortSlave):
    author = "cosim"
    description = "Mechatronic strut (layouts MS1-MS4): ball-screw inerter + PM machine + swappable circuit"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("layout", "MS1", "MS1 | MS2 | MS3 | MS4 (002 Fig. 3)")
        self.parameter("b_m", 0.0, "ball-screw inertance", "kg")
        self.parameter("c_m", 0.0, "mechanical damping of the unit", "N.s/m")
        self.parameter("k", 0.0, "parallel spring", "N/m")
        self.parameter("b", 0.0, "layout inerter (MS2 parallel, MS3/MS4 series)", "kg")
        self.parameter("c", 0.0, "layout damper (MS2/MS4 series, MS3 parallel)", "N.s/m")
        self.parameter("K_m", 70560.0, "machine constant K_e*K_f (002 paper)")
        self.parameter("R_a", 2.3, "armature resistance", "Ohm")
        self.parameter("L_a", 0.7e-3, "armature inductance", "H")
        for n in range(1, N_CIRCUITS + 1):
            self.parameter(f"circuit{n}", "open", f"circuit {n}: netlist, 'tf: num / den', open or short")
        self.parameter("schedule", "", "speed schedule 'SPEED:INDEX, ...' [m/s] (empty: the circuit input)")
        self.parameter("nonlinear", False, "screw elasticity, backlash and Stribeck friction (MS1)")
        self.parameter("k_s", 133.59e3, "screw elasticity (002: 133.59 kN/m)", "N/m")
        self.parameter("c_s", 726.76, "screw damping (002: 726.76 Ns/m)", "N.s/m")
        self.parameter("epsilon", 0.1e-6, "backlash, dead zone ± (002: 0.1 um)", "m")
        self.parameter("F_s", 16.89, "static friction (002: 16.89 N)", "N")
        self.parameter("alpha", 0.8958, "F_c / F_s (002: 0.8958)")
        self.parameter("v_s", 15.46e-3, "Stribeck velocity (002: 15.46 mm/s)", "m/s")
        self.parameter("F_v", 0.0016, "viscous friction (002: 0.0016 Ns/m)", "N.s/m")
        self.limits(("b_m", "c_m", "k", "b", "c", "K_m", "R_a", "k_s", "c_s", "epsilon", "F_s", "F_v"), min=0.0)
        self.limits(("alpha",), min=0.0, max=1.0)
        self.limits(("L_a", "v_s"), min=0.0, strict=True)
        for name in KINEMATIC:
            self.input(name, 0.0, "terminal motion", {"x": "m", "v": "m/s", "a": "m/s2"}[name[-1]])
        self.input("circuit", 1.0, "active circuit (1, 2, 3)")
        self.input("speed", 0.0, "speed for the circuit schedule", "m/s")
        self.output("top.z.F", lambda: -self.force(), KINEMATIC, "force on the top body", "N")
        self.output("bottom.z.F", self.force, KINEMATIC, "force on the bottom body", "N")
        self.output("force", self.force, KINEMATIC, "strut force, tension positive", "N")
        self.output("deflection", self.delta, ("top.z.x", "bottom.z.x"), "extension x_top - x_bottom", "m")
        self.output("current", self.current, ("top.z.v", "bottom.z.v"), "machine current", "A")
        self.output("voltage", self.voltage, ("top.z.v", "bottom.z.v"), "voltage across Z_e", "V")
        self.output("power", lambda: self.emf() * self.current(), ("top.z.v", "bottom.z.v"),
                    "electrical power into the circuit", "W")
        self.output("work", lambda: self.work, (), "work done on the strut", "J")
        self.output("energy_stored", self.stored, ("top.z.x", "bottom.z.x", "top.z.v", "bottom.z.v"),
                    "energy stored now", "J")
        self.output("energy_dissipated", lambda: self.dissipated, (), "energy dissipated so far", "J")
        self.output("circuit_energy_dissipated", lambda: self.dissipated_circuit, (),
                    "energy dissipated in R_a and the circuit so far", "J")
        self.output("active_circuit", lambda: float(self.active + 1), (), "circuit in use")
        for term in TERMINALS:
            self.impedance_outputs(term, ("z",), self.impedance, KINEMATIC)
        self.initialise()

    # -- set-up --------------------------------------------------------------------
    def initialise(self):
        p = self.p
        if p["K_m"] < 0 or p["R_a"] < 0 or not p["L_a"] > 0:
            raise ValueError("need K_m >= 0, R_a >= 0 and L_a > 0")
        if p["layout"] not in LAYOUTS:
            raise ValueError(f"layout must be one of {', '.join(LAYOUTS)}, got {p['layout']!r}")
        (sb, sc), (pb, pc) = LAYOUTS[p["layout"]]
        self.b_ser, self.c_ser = sb * p["b"], sc * p["c"]
        self.b_par, self.c_par = pb * p["b"], pc * p["c"]
        self.series = p["layout"] != "MS1"
        self.nl = bool(p["nonlinear"])
        if self.nl and self.series:
            raise ValueError("the nonlinear model is available for layout MS1")
        if self.series and not self.b_ser + p["b_m"] > 0:
            raise ValueError(f"layout {p['layout']} needs b_m (or its series inerter b) > 0")
        if self.nl and not p["b_m"] > 0:
            raise ValueError("the nonlinear model needs b_m > 0 (the screw's inertance)")
        self.K = float(np.sqrt(p["K_m"]))
        self.circuits = [cc.parse(p[f"circuit{n}"], p["R_a"], p["L_a"]) for n in range(1, N_CIRCUITS + 1)]
        self.schedule = []
        if str(p["schedule"]).count(",") >= MAX_SCHEDULE:
            raise ValueError(f"schedule: more than the {MAX_SCHEDULE} items a schedule may have")
        for item in filter(None, (s.strip() for s in str(p["schedule"]).split(","))):
            try:
                sp, idx = item.split(":")
                self.schedule.append((float(sp), int(idx)))
            except ValueError:
                raise ValueError(f"schedule item {item!r}: expected SPEED:INDEX") from None
        self.schedule.sort()
        self.h = net.H_FIRST
        self.active = self._requested()
        self._build(self.active)
        self.x = np.zeros(self.circuits[self.active].n)
        self.vp = self.rate()  # velocity of the unit's moving side (the node); = terminal rate in MS1
        self.y = self.delta()  # screw displacement (nonlinear model)
        self.work = 0.0
        self.dissipated = 0.0
        self.dissipated_circuit = 0.0
        self.prev = self._point()

    def _build(self, k):
        """Linear state space of circuit k with the node: z = [v_p, x] driven by u = [v, a]."""
        c, p = self.circuits[k], self.p
        K, n = self.K, c.n
        if not self.series:  # MS1: x' = A x + B K v
            A = c.A
            B = np.zeros((n, 2))
            if n:
                B[:, 0] = c.B * K
        else:
            bt = self.b_ser + p["b_m"]
            A = np.zeros((n + 1, n + 1))
            A[0, 0] = -(self.c_ser + p["c_m"] + K * K * c.D) / bt
            if n:
                A[0, 1:] = -K * c.C / bt
                A[1:, 0] = c.B * K
                A[1:, 1:] = c.A
            B = np.zeros((n + 1, 2))
            B[0] = (self.c_ser / bt, self.b_ser / bt)
        self.hold = net.FirstOrderHold(A, B) if A.shape[0] else None
        self.sub = cc.Integrator(c)
        self._real = None if self.nl else net.realise_admittance(*self._admittance(c))
        self._imp_h = None

    def _admittance(self, c) -> tuple:
        """Y(s) = F/v of the strut with circuit c (layout formulas in the module docstring)."""
        p = self.p
        num, den = c.admittance_tf()
        unit = (np.polyadd(np.polymul([p["b_m"], p["c_m"]], den), p["K_m"] * num), den)  # Y_ms
        y = net.parallel((np.array([p["k"]]), np.array([1.0, 0.0])),
                         (np.array([self.b_par, self.c_par]), np.array([1.0])))
        if self.series:
            unit = net.series((np.array([self.b_ser, self.c_ser]), np.array([1.0])), unit)
        return net.parallel(y, unit)

    def impedance(self) -> np.ndarray:
        """(K, C, B) at either terminal [N/m, N·s/m, kg]."""
        p = self.p
        if self.nl:
            on = abs(self.delta() - self.y) > p["epsilon"]
            return np.array([p["k"] + on * p["k_s"], self.c_par + on * p["c_s"], self.b_par], dtype=float)
        if self._imp_h != self.h:
            r = self._real
            self._imp, self._imp_h = np.array(imp.step_impedance(r.d, r.A, r.B, r.C, self.h)), self.h
        return self._imp

    def _requested(self) -> int:
        if self.schedule:
            idx = self.schedule[0][1]
            for sp, i in self.schedule:
                if abs(self.u["speed"]) >= sp:
                    idx = i
        else:
            idx = round(self.u["circuit"])
        return int(min(max(idx, 1), N_CIRCUITS)) - 1

    # -- physics at the current point ------------------------------------------------
    def delta(self):
        return self.u["top.z.x"] - self.u["bottom.z.x"]

    def rate(self):
        return self.u["top.z.v"] - self.u["bottom.z.v"]

    def accel(self):
        return self.u["top.z.a"] - self.u["bottom.z.a"]

    def unit_rate(self):
        return self.vp if (self.series or self.nl) else self.rate()

    def emf(self):
        return self.K * self.unit_rate()

    def current(self):
        c = self.circuits[self.active]
        return c.current(self.x, self.emf()) if c.n else float(c.D * self.emf())

    def voltage(self):
        c = self.circuits[self.active]
        return c.quantity("v_terminal", self.x, self.emf()) if "v_terminal" in c.quantities else 0.0

    def _link(self, d, v, y, vy):
        """Nonlinear model: force of the elastic link with backlash, terminal → screw [N]."""
        p, eps = self.p, self.p["epsilon"]
        q = d - y
        if q > eps:
            return p["k_s"] * (q - eps) + p["c_s"] * (v - vy)
        if q < -eps:
            return p["k_s"] * (q + eps) + p["c_s"] * (v - vy)
        return 0.0

    def _friction(self, v):
        p = self.p
        s = np.tanh(v / (p["v_s"] / 100.0))
        return p["F_s"] * (p["alpha"] + (1 - p["alpha"]) * np.exp(-abs(v) / p["v_s"])) * s + p["F_v"] * v

    def force(self):
        p = self.p
        f = p["k"] * self.delta() + self.b_par * self.accel() + self.c_par * self.rate()
        if self.nl:
            return f + self._link(self.delta(), self.rate(), self.y, self.vp)
        if not self.series:
            return f + p["b_m"] * self.accel() + p["c_m"] * self.rate() + self.K * self.current()
        # through the series part: b_s (a - a_p) + c_s (v - v_p)
        return f + self.b_ser * (self.accel() - self._node_acc()) + self.c_ser * (self.rate() - self.vp)

    def _node_acc(self):
        p = self.p
        bt = self.b_ser + p["b_m"]
        return (self.b_ser * self.accel() + self.c_ser * self.rate() - (self.c_ser + p["c_m"]) * self.vp
                - self.K * self.current()) / bt

    def _electric_energy(self, c, x, e):
        stored = c.energy_stored(x, e)
        if stored is None:  # Z_e's storage unknown: only the armature inductance is counted
            i = c.current(x, e) if c.n else 0.0
            stored = 0.5 * self.p["L_a"] * i * i
        return stored

    def stored(self):
        p = self.p
        e = self.emf()
        s = 0.5 * p["k"] * self.delta() ** 2 + 0.5 * self.b_par * self.rate() ** 2
        s += self._electric_energy(self.circuits[self.active], self.x, e)
        if self.nl:
            q = self.delta() - self.y
            dz = q - np.sign(q) * p["epsilon"] if abs(q) > p["epsilon"] else 0.0
            return s + 0.5 * p["b_m"] * self.vp ** 2 + 0.5 * p["k_s"] * dz * dz
        if self.series:
            return s + 0.5 * self.b_ser * (self.rate() - self.vp) ** 2 + 0.5 * p["b_m"] * self.vp ** 2
        return s + 0.5 * p["b_m"] * self.rate() ** 2

    def _circuit_dissipation_rate(self):
        c, p = self.circuits[self.active], self.p
        e = self.emf()
        pd = c.power_dissipated(self.x, e)
        if pd is None:  # transfer function without a storage function: all but L_a dissipates
            i = self.current()
            di = float(c.C @ (c.A @ self.x + c.B * e)) if c.n else 0.0
            pd = e * i - p["L_a"] * i * di
        return pd

    def _dissipation_rate(self):
        p = self.p
        v, vp = self.rate(), self.unit_rate()
        d = self._circuit_dissipation_rate() + self.c_par * v * v + p["c_m"] * vp * vp
        if self.series:
            d += self.c_ser * (v - vp) ** 2
        if self.nl:
            q = self.delta() - self.y
            if abs(q) > p["epsilon"]:
                d += p["c_s"] * (v - vp) ** 2
            d += self._friction(vp) * vp
        return d

    def _point(self):
        return {"u": (self.rate(), self.accel()), "d": self.delta(), "P": self.force() * self.rate(),
                "D": self._dissipation_rate(), "Dc": self._circuit_dissipation_rate()}

    # -- stepping ----------------------------------------------------------------------
    def do_step(self, current_time, step_size):
        h = step_size
        want = self._requested()
        if want != self.active:
            old = self.circuits[self.active]
            e0 = self.K * (self.vp if (self.series or self.nl) else self.prev["u"][0])
            known = old.known_quantities(self.x, e0) if old.n else {}
            before = self._electric_energy(old, self.x, e0)
            self.active = want
            self.x = self.circuits[want].state_for(known, e0)
            self._build(want)
            # what stays in elements that left the circuit is gone from the system: count it dissipated
            lost = before - self._electric_energy(self.circuits[want], self.x, e0)
            self.dissipated += lost
            self.dissipated_circuit += lost
        u0, u1 = np.array(self.prev["u"]), np.array((self.rate(), self.accel()))
        if self.nl:
            self._step_nonlinear(h, self.prev["d"], u0[0])
        elif self.hold is not None:
            z = self.x if not self.series else np.concatenate([[self.vp], self.x])
            z = self.hold.step(z, u0, u1, h)
            if self.series:
                self.vp, self.x = float(z[0]), z[1:]
            else:
                self.x = z
        now = self._point()
        self.work += 0.5 * h * (self.prev["P"] + now["P"])
        self.dissipated += 0.5 * h * (self.prev["D"] + now["D"])
        self.dissipated_circuit += 0.5 * h * (self.prev["Dc"] + now["Dc"])
        self.prev = now
        self.h = h
        self.time = current_time + step_size
        return True

    def _step_nonlinear(self, h, d0, v0):
        """Screw (y, v_y) by RK4 sub-steps with the terminal motion linear over the step; the
        circuit exactly over each sub-step for the EMF linear between its ends."""
        p = self.p
        d1, v1 = self.delta(), self.rate()
        w = np.sqrt((p["k_s"] + 1e-9) / p["b_m"])
        n = substeps(h, min(1e-4, 0.2 / w), f"the screw of b_m {p['b_m']:g} kg and k_s {p['k_s']:g} N/m")
        dt = h / n
        c = self.circuits[self.active]
        for k in range(n):
            i_now = c.current(self.x, self.K * self.vp) if c.n else float(c.D * self.K * self.vp)

            def acc(tau, y, vy, i=i_now):  # tau: time since the step's start [s]
                d, v = d0 + (d1 - d0) * tau / h, v0 + (v1 - v0) * tau / h
                return (self._link(d, v, y, vy) - p["c_m"] * vy - self.K * i - self._friction(vy)) / p["b_m"]

            v_start = self.vp
            self.y, self.vp = rk4_second_order(acc, k * dt, self.y, self.vp, dt)
            if c.n:
                self.x = self.sub.step(self.x, self.K * v_start, self.K * self.vp, dt)

    def internal_state(self):
        return {"x": self.x.copy(), "active": self.active, "work": self.work, "dissipated": self.dissipated,
                "dissipated_circuit": self.dissipated_circuit, "prev": dict(self.prev), "vp": self.vp, "y": self.y}

    def restore_internal_state(self, s):
        if s["active"] != self.active:
            self.active = s["active"]
            self._build(self.active)
        self.x = np.array(s["x"], dtype=float)
        self.work, self.dissipated, self.dissipated_circuit = s["work"], s["dissipated"], s["dissipated_circuit"]
        self.prev = dict(s["prev"])
        self.vp, self.y = s["vp"], s["y"]
