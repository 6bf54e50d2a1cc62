"""Mechatronic strut: ball-screw inerter b_m, damping c_m, parallel spring k and a
permanent-magnet machine whose terminals see a swappable electrical circuit Z_e.

Admittance (002 paper, eq. 1): Y(s) = F/v = b_m s + c_m + K_m / (R_a + s L_a + Z_e(s)),
plus the parallel spring k/s.  Terminals ``top`` and ``bottom`` on axis z as for the
passive strut (extension δ = x_top − x_bottom, ``force`` tension-positive, the top body
feels −force).  K_m [N²/(A²)·Ω… = V·N/(A·m)] is split into equal EMF and force constants
K = sqrt(K_m): back-EMF e = K·δ' [V], machine force K·i [N].

Circuits ``circuit1`` … ``circuit3`` (strings), selected by the input ``circuit``
(1, 2, 3; changes take effect at the next step):

* ``EXPR; NAME=VALUE, …`` — a netlist of R…, L…, C… with ``+`` series and ``||`` parallel,
  e.g. ``(C + (R2 || R3)) || (L + R1); C=5.8875e-7, L=0.1717, R1=5.0954e-3, R2=180.91, R3=1.7345e6``
  (the 002 paper's eq. 3 circuit for Z_e^sy);
* ``tf: n2 n1 n0 / d2 d1 d0`` — Z_e = N(s)/D(s) [Ω], coefficients highest power first;
* ``open`` (Z_e = ∞, no current) or ``short`` (Z_e = 0).

On a switch the new circuit starts from the same machine current and, for elements of
the same name, the same inductor currents and capacitor voltages.  Electrical states are
integrated exactly (matrix exponential) for e linear over the step.

Outputs besides the forces: ``current`` [A], ``voltage`` [V] across Z_e, ``power`` [W]
the machine delivers to the circuit (e·i), ``work`` [J] done on the strut by its
terminals, ``energy_stored`` [J] (½ b_m δ'² + ½ k δ² + inductors and capacitors) and
``energy_dissipated`` [J] (c_m and resistors).  For a transfer-function circuit Z_e the
storage comes from the positive-real lemma (a passive realisation's xᵀPx); if none is
found its energy counts as dissipated.  At a switch, energy left in elements that leave
the circuit counts as dissipated (new elements start empty), so work = stored + dissipated.
"""
import numpy as np

from cosim_kernel import circuit as cc
from cosim_kernel.slave import PortSlave

TERMINALS = ("top", "bottom")
KINEMATIC = tuple(f"{t}.z.{q}" for t in TERMINALS for q in "xva")
N_CIRCUITS = 3


def parse_circuit(text: str, Ra: float, La: float) -> cc.Circuit:
    try:
        return cc.parse(text, Ra, La)
    except cc.CircuitError as e:
        raise ValueError(str(e)) from None


class CosimMechatronic(PortSlave):
    author = "cosim"
    description = "Mechatronic strut: ball-screw inerter + PM machine with a swappable circuit (axis z)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("b_m", 0.0, "ball-screw inertance", "kg")
        self.parameter("c_m", 0.0, "mechanical damping", "N.s/m")
        self.parameter("k", 0.0, "parallel spring", "N/m")
        self.parameter("K_m", 70560.0, "machine constant K_e*K_f (002 paper)")
        self.parameter("R_a", 2.3, "armature resistance", "Ohm")
        self.parameter("L_a", 0.7e-3, "armature inductance", "H")
        for n in range(1, N_CIRCUITS + 1):
            self.parameter(f"circuit{n}", "open", f"circuit {n}: netlist, 'tf: num / den', open or short")
        for name in KINEMATIC:
            self.input(name, 0.0, "terminal motion", {"x": "m", "v": "m/s", "a": "m/s2"}[name[-1]])
        self.input("circuit", 1.0, "active circuit (1, 2, 3)")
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
        self.output("active_circuit", lambda: float(self.active + 1), (), "circuit in use")
        self.initialise()

    # -- set-up --------------------------------------------------------------------
    def initialise(self):
        p = self.p
        if p["K_m"] < 0 or p["R_a"] < 0 or not p["L_a"] > 0:
            raise ValueError("need K_m >= 0, R_a >= 0 and L_a > 0")
        self.K = float(np.sqrt(p["K_m"]))
        self.circuits = [parse_circuit(p[f"circuit{n}"], p["R_a"], p["L_a"]) for n in range(1, N_CIRCUITS + 1)]
        self.integrators = [cc.Integrator(c) for c in self.circuits]
        self.active = self._requested()
        self.x = np.zeros(self.circuits[self.active].n)
        self.work = 0.0
        self.dissipated = 0.0
        self.prev = self._point()

    def _requested(self) -> int:
        return int(min(max(round(self.u["circuit"]), 1), N_CIRCUITS)) - 1

    # -- physics at the current point ------------------------------------------------
    def delta(self):
        return self.u["top.z.x"] - self.u["bottom.z.x"]

    def rate(self):
        return self.u["top.z.v"] - self.u["bottom.z.v"]

    def emf(self):
        return self.K * self.rate()

    def current(self):
        c = self.circuits[self.active]
        return c.current(self.x, self.emf()) if c.n else float(c.D * self.emf())

    def voltage(self):
        c = self.circuits[self.active]
        return c.quantity("v_terminal", self.x, self.emf()) if "v_terminal" in c.quantities else 0.0

    def force(self):
        u, p = self.u, self.p
        return (p["k"] * self.delta() + p["c_m"] * self.rate() + p["b_m"] * (u["top.z.a"] - u["bottom.z.a"])
                + self.K * self.current())

    def _electric_energy(self, c, x, e):
        stored = c.energy_stored(x, e)
        if stored is None:  # Z_e's storage unknown: only the armature inductance is counted
            i = c.current(x, e) if c.n else 0.0
            stored = 0.5 * self.p["L_a"] * i * i
        return stored

    def stored(self):
        electric = self._electric_energy(self.circuits[self.active], self.x, self.emf())
        return 0.5 * self.p["b_m"] * self.rate() ** 2 + 0.5 * self.p["k"] * self.delta() ** 2 + electric

    def _dissipation_rate(self):
        c = self.circuits[self.active]
        e = self.emf()
        pd = c.power_dissipated(self.x, e)
        if pd is None:  # transfer function: what is not in L_a counts as dissipated
            i = self.current()
            pd = e * i - self.p["L_a"] * i * self._di_dt(e)
        return self.p["c_m"] * self.rate() ** 2 + pd

    def _di_dt(self, e):
        c = self.circuits[self.active]
        if not c.n:
            return 0.0
        return float(c.C @ (c.A @ self.x + c.B * e))

    def _point(self):
        return {"e": self.emf(), "P": self.force() * self.rate(), "D": self._dissipation_rate()}

    # -- stepping ----------------------------------------------------------------------
    def do_step(self, current_time, step_size):
        h = step_size
        e0 = self.prev["e"]
        want = self._requested()
        if want != self.active:
            old = self.circuits[self.active]
            known = old.known_quantities(self.x, e0) if old.n else {}
            before = self._electric_energy(old, self.x, e0)
            self.active = want
            self.x = self.circuits[want].state_for(known, e0)
            # what stays in elements that left the circuit is gone from the system: count it dissipated
            self.dissipated += before - self._electric_energy(self.circuits[want], self.x, e0)
        e1 = self.emf()
        self.x = self.integrators[self.active].step(self.x, e0, e1, h)
        now = self._point()
        self.work += 0.5 * h * (self.prev["P"] + now["P"])
        self.dissipated += 0.5 * h * (self.prev["D"] + now["D"])
        self.prev = now
        self.time = current_time + step_size
        return True

    def internal_state(self):
        return {"x": self.x.copy(), "active": self.active, "work": self.work, "dissipated": self.dissipated,
                "prev": dict(self.prev)}

    def restore_internal_state(self, s):
        self.x = np.array(s["x"], dtype=float)
        self.active, self.work, self.dissipated = s["active"], s["work"], s["dissipated"]
        self.prev = dict(s["prev"])
