"""One-axis rigid mass (quarter-car sprung/unsprung mass, bogie, wheel).

Ports ``top`` and ``bottom`` on axis z: outputs ``top.z.x/.v/.a`` [m, m/s, m/s²]
(the same motion at both ports of a rigid 1-D body) and force inputs
``top.z.F``, ``bottom.z.F`` [N]; a further input ``F_ext`` [N] takes an external
force (a force step, a test load).  Parameters: ``m`` [kg], initial ``x0`` [m]
and ``v0`` [m/s].  Motion is a perturbation about static equilibrium (no
gravity).

Impedance (inputs ``<port>.z.K/.C/.B`` [N/m, N·s/m, kg], the sum over the elements
attached there): over a step the attached force is F − K·(x − x_n) − C·(v − v_n) − B·a,
F the force input for the step and x_n, v_n the motion at the step's start, and the
motion is integrated exactly: (m + B)·a + C·v + K·x = F + F_ext + K·x_n + C·v_n.  At a
communication point a = (F + F_ext)/(m + B).  Without impedance the forces are held
over the step (the master supplies their value at mid-step) and the motion integrated
exactly.
"""
import numpy as np

from cosim_kernel.integrators import LinearStep
from cosim_kernel.slave import PortSlave

PORTS = ("top", "bottom")
FORCES = tuple(f"{p}.z.F" for p in PORTS) + ("F_ext",)


class CosimMass(PortSlave):
    author = "cosim"
    description = "One-axis rigid mass with ports top and bottom (axis z), impedance inputs"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("m", 1.0, "mass", "kg")
        self.parameter("x0", 0.0, "initial displacement", "m")
        self.parameter("v0", 0.0, "initial velocity", "m/s")
        self.limits(("m",), min=0.0, strict=True)
        for f in FORCES:
            self.input(f, 0.0, "force on the body", "N")
        for p in PORTS:
            self.impedance_inputs(p, ("z",))
        self.x = 0.0
        self.v = 0.0
        self.stepper = LinearStep(1)
        self._key = None
        deps = FORCES + tuple(f"{p}.z.B" for p in PORTS)
        for p in PORTS:
            self.output(f"{p}.z.x", lambda: self.x, (), "displacement", "m")
            self.output(f"{p}.z.v", lambda: self.v, (), "velocity", "m/s")
            self.output(f"{p}.z.a", self.acceleration, deps, "acceleration", "m/s2")

    def initialise(self):
        if not self.p["m"] > 0.0:
            raise ValueError(f"m must be > 0 kg, got {self.p['m']}")
        self.x = float(self.p["x0"])
        self.v = float(self.p["v0"])

    def _impedance(self) -> tuple[float, float, float]:
        top, bot = self.arrays["top"], self.arrays["bottom"]  # (K, C, B) each
        return float(top[0] + bot[0]), float(top[1] + bot[1]), float(top[2] + bot[2])

    def acceleration(self) -> float:
        u = self.u
        B = float(self.arrays["top"][2] + self.arrays["bottom"][2])
        return (u["top.z.F"] + u["bottom.z.F"] + u["F_ext"]) / (self.p["m"] + B)

    def do_step(self, current_time, step_size):
        h = step_size
        K, C, B = self._impedance()
        if K == 0.0 and C == 0.0:  # forces held: free flight of m + B
            a = self.acceleration()
            self.x += h * self.v + 0.5 * h * h * a
            self.v += h * a
        else:
            u = self.u
            key = (K, C, B, h)
            if key != self._key:
                self.stepper.set(np.array([[self.p["m"] + B]]), np.array([[C]]), np.array([[K]]), h)
                self._key = key
                (self._p00, self._p01), (self._p10, self._p11) = self.stepper.phi.tolist()
                self._g0, self._g1 = (float(v) for v in self.stepper.gam[:, 0])
            g = u["top.z.F"] + u["bottom.z.F"] + u["F_ext"] + K * self.x + C * self.v
            x, v = self.x, self.v
            self.x = self._p00 * x + self._p01 * v + self._g0 * g
            self.v = self._p10 * x + self._p11 * v + self._g1 * g
        self.time = current_time + step_size
        return True

    def internal_state(self):
        return {"x": self.x, "v": self.v}

    def restore_internal_state(self, s):
        self.x, self.v = s["x"], s["v"]
