"""Tyre–road point contact: a vertical spring k_t with optional damper c_t.

Terminals ``top`` (the wheel) and ``road`` on axis z: inputs ``<t>.z.x/.v``
[m, m/s]; outputs ``<t>.z.F`` [N], the force on each side.  Compression
Δ = x_road − x_wheel; the wheel feels F = k·Δ + c·dΔ/dt.

Displacements are perturbations about static equilibrium.  With
``liftoff`` = true the tyre cannot pull: the total load F_static + F is
clipped at zero, so the static wheel load ``F_static`` [N] must be given
(quarter car: (m_s + m_u)·g).  ``contact`` is 1 while the tyre touches.
Impedance at the wheel: ``top.z.K`` = k and ``top.z.C`` = c; with ``liftoff``, only
while the tyre carries at least 10 % of F_static (near lift-off the tyre may leave the
road within the step, so its spring stays explicit).
"""
import numpy as np

from cosim_kernel.slave import PortSlave

INPUTS = ("top.z.x", "top.z.v", "road.z.x", "road.z.v")
FIRM = 0.1  # with lift-off, the impedance is reported while the load is above this share of F_static


class CosimTyre(PortSlave):
    author = "cosim"
    description = "Tyre-road point contact (axis z), optional lift-off"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("k", 192000.0, "tyre vertical stiffness", "N/m")
        self.parameter("c", 0.0, "tyre damping", "N.s/m")
        self.parameter("liftoff", False, "allow the tyre to leave the road")
        self.parameter("F_static", 3560.0, "static wheel load (used with liftoff)", "N")
        self.limits(("k",), min=0.0, strict=True)
        self.limits(("c", "F_static"), min=0.0)
        for name in INPUTS:
            self.input(name, 0.0, "terminal motion", "m" if name.endswith("x") else "m/s")
        self.output("top.z.F", self.force, INPUTS, "force on the wheel", "N")
        self.output("road.z.F", lambda: -self.force(), INPUTS, "force on the road", "N")
        self.output("load", self.force, INPUTS, "dynamic tyre load (force on the wheel)", "N")
        self.output("deflection", self.compression, ("top.z.x", "road.z.x"), "compression x_road - x_wheel", "m")
        self.output("contact", lambda: 1.0 if self.in_contact() else 0.0, INPUTS, "1 while in contact")
        self.impedance_outputs("top", ("z",), self.impedance, INPUTS, kinds="KC")

    def impedance(self) -> np.ndarray:
        """(K, C) at the wheel; near lift-off the tyre may leave the road within the step: its spring
        stays explicit."""
        if self.p["liftoff"] and not self.p["F_static"] + self._linear() > FIRM * self.p["F_static"]:
            return np.zeros(2)
        return np.array([float(self.p["k"]), float(self.p["c"])])

    def compression(self) -> float:
        return self.u["road.z.x"] - self.u["top.z.x"]

    def _linear(self) -> float:
        u = self.u
        return self.p["k"] * (u["road.z.x"] - u["top.z.x"]) + self.p["c"] * (u["road.z.v"] - u["top.z.v"])

    def in_contact(self) -> bool:
        return (not self.p["liftoff"]) or self.p["F_static"] + self._linear() > 0.0

    def force(self) -> float:
        f = self._linear()
        if self.p["liftoff"] and self.p["F_static"] + f < 0.0:
            return -float(self.p["F_static"])
        return f

    def do_step(self, current_time, step_size):
        self.time = current_time + step_size
        return True
