"""One-axis rigid mass (quarter-car sprung/unsprung mass, bogie, wheel).

Ports ``top`` and ``bottom`` on axis z: outputs ``top.z.x/.v/.a`` [m, m/s, m/s²]
(the same motion at both ports of a rigid 1-D body) and force inputs
``top.z.F``, ``bottom.z.F`` [N]; a further input ``F_ext`` [N] takes an external
force (a force step, a test load).  Parameters: ``m`` [kg], initial ``x0`` [m]
and ``v0`` [m/s].  Motion is a perturbation about static equilibrium (no
gravity).  Over a step the input forces are held (the master supplies their
value at mid-step when it extrapolates) and the motion is integrated exactly.
"""
from cosim_kernel.slave import PortSlave

PORTS = ("top", "bottom")
FORCES = tuple(f"{p}.z.F" for p in PORTS) + ("F_ext",)


class CosimMass(PortSlave):
    author = "cosim"
    description = "One-axis rigid mass with ports top and bottom (axis z)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("m", 1.0, "mass", "kg")
        self.parameter("x0", 0.0, "initial displacement", "m")
        self.parameter("v0", 0.0, "initial velocity", "m/s")
        for f in FORCES:
            self.input(f, 0.0, "force on the body", "N")
        self.x = 0.0
        self.v = 0.0
        for p in PORTS:
            self.output(f"{p}.z.x", lambda: self.x, (), "displacement", "m")
            self.output(f"{p}.z.v", lambda: self.v, (), "velocity", "m/s")
            self.output(f"{p}.z.a", self.acceleration, FORCES, "acceleration", "m/s2")

    def initialise(self):
        if not self.p["m"] > 0.0:
            raise ValueError(f"m must be > 0 kg, got {self.p['m']}")
        self.x = float(self.p["x0"])
        self.v = float(self.p["v0"])

    def acceleration(self) -> float:
        u = self.u
        return (u["top.z.F"] + u["bottom.z.F"] + u["F_ext"]) / self.p["m"]

    def do_step(self, current_time, step_size):
        a = self.acceleration()
        h = step_size
        self.x += h * self.v + 0.5 * h * h * a
        self.v += h * a
        self.time = current_time + step_size
        return True

    def internal_state(self):
        return {"x": self.x, "v": self.v}

    def restore_internal_state(self, s):
        self.x, self.v = s["x"], s["v"]
