"""Three-axis suspension element: one k/c/b network per axis x, y, z between two bodies (kernel).

The rail vehicle's suspension at one point (a primary axlebox, a secondary
side): terminals ``top`` (the upper body's port) and ``bottom``, each with axes
x, y, z: inputs ``<t>.<axis>.x/.v/.a`` [m, m/s, m/s²], outputs ``<t>.<axis>.F``
[N] (``.a`` only in ``suspension_inerter``).  Connect whole ports: ``{"from": "bogie1.p1l", "to": "pw1l.top"}``.  Per
axis, extension δ = x_top − x_bottom and the network force (tension positive;
the top body feels −force, the bottom +force) of ``network_<axis>`` over the
elements ``k_<axis>``, ``k2_<axis>``, ``k3_<axis>`` [N/m], ``c_<axis>``,
``c2_<axis>`` [N·s/m], ``b_<axis>``, ``b2_<axis>`` [kg] (see
cosim_kernel.network; write the network with the plain names, e.g.
``k || (k2 + c)``).  One FMU instead of three one-axis struts: the same physics
as ``strut``, a third of the co-simulation traffic.  Impedance outputs
``<t>.<axis>.K/.C/.B`` per axis, the same at both terminals (see cosim_kernel.impedance;
``.B`` is zero in ``suspension``, whose networks pass no acceleration through).
"""
import numpy as np

from . import network as net
from .slave import PortSlave

AXES = ("x", "y", "z")
ELEMENTS = {"k": "N/m", "k2": "N/m", "k3": "N/m", "c": "N.s/m", "c2": "N.s/m", "b": "kg", "b2": "kg"}


class SuspensionSlave(PortSlave):
    """``ACCELERATION`` False: the terminals take x and v only, and every network must transmit no
    force directly from acceleration (no inerter in a parallel branch): the element then adds no
    algebraic loop to the co-simulation.  True: the terminals also take .a."""

    ACCELERATION = True

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for ax in AXES:
            self.parameter(f"network_{ax}", "k || c", f"network along {ax}")
            for name, unit in ELEMENTS.items():
                self.parameter(f"{name}_{ax}", 0.0, f"element {name} along {ax}", unit)
        self.limits([f"{name}_{ax}" for ax in AXES for name in ELEMENTS], min=0.0)
        self.q = "xva" if self.ACCELERATION else "xv"
        for t in ("top", "bottom"):
            for ax in AXES:
                for q in self.q:
                    self.input(f"{t}.{ax}.{q}", 0.0, "terminal motion", {"x": "m", "v": "m/s", "a": "m/s2"}[q])
        # the input names per axis, formatted once (f-strings in the step cost more than the physics)
        self._keys = [(ax,) + tuple(f"{t}.{ax}.{q}" for q in "xva" for t in ("top", "bottom")) for ax in AXES]
        out = self.outputs  # one vector per set of inputs: (top F, bottom F, force, deflection) per axis
        for i, ax in enumerate(AXES):
            deps = tuple(f"{t}.{ax}.{q}" for t in ("top", "bottom") for q in self.q)
            self.array_output(f"top.{ax}.F", out, 4 * i, deps, f"force on the top body ({ax})", "N")
            self.array_output(f"bottom.{ax}.F", out, 4 * i + 1, deps, f"force on the bottom body ({ax})", "N")
            self.array_output(f"force_{ax}", out, 4 * i + 2, deps, f"element force along {ax}, tension +", "N")
            self.array_output(f"deflection_{ax}", out, 4 * i + 3, (f"top.{ax}.x", f"bottom.{ax}.x"),
                              f"extension along {ax}", "m")
        self._imp, self._imp_h = None, None
        for t in ("top", "bottom"):
            self.impedance_outputs(t, AXES, self.impedance, kinds="KCB" if self.ACCELERATION else "KC")
        self.initialise()

    def initialise(self):
        self._out = None
        self._imp = None
        self.nets = {}
        for ax in AXES:
            values = {name: float(self.p[f"{name}_{ax}"]) for name in ELEMENTS}
            try:
                self.nets[ax] = net.NetworkForce(self.p[f"network_{ax}"], values, allowed=ELEMENTS)
            except net.NetworkError as e:
                raise ValueError(f"network_{ax}: {e}") from None
            if not self.ACCELERATION and self.nets[ax].uses_acceleration:
                raise ValueError(f"network_{ax} {self.p[f'network_{ax}']!r} passes acceleration straight "
                                 f"through (an inerter in parallel): use the FMU 'suspension_inerter'")
            u = self.u
            self.nets[ax].start(u[f"top.{ax}.x"] - u[f"bottom.{ax}.x"], u[f"top.{ax}.v"] - u[f"bottom.{ax}.v"])

    def impedance(self) -> np.ndarray:
        """K, C (and B) per axis at either terminal, in the order of the impedance outputs."""
        vec = self._imp
        if vec is None:
            n = 3 if self.ACCELERATION else 2
            vec = self._imp = np.array([v for a in AXES for v in self.nets[a].impedance()[:n]])
        return vec

    def set_real(self, vrs, values):
        super().set_real(vrs, values)
        self._out = None

    def outputs(self) -> np.ndarray:
        """(−force, force, force, extension) per axis [N, N, N, m], computed once per set of inputs."""
        out = self._out
        if out is None:
            u, acc, nets, vals = self.u, self.ACCELERATION, self.nets, []
            for ax, tx, bx, tv, bv, ta, ba in self._keys:
                d = u[tx] - u[bx]
                f = nets[ax].force(d, u[tv] - u[bv], u[ta] - u[ba] if acc else 0.0)
                vals += (-f, f, f, d)
            out = self._out = np.array(vals)
        return out

    def do_step(self, current_time, step_size):
        u = self.u
        for ax, tx, bx, tv, bv, _, _ in self._keys:
            self.nets[ax].step(u[tx] - u[bx], u[tv] - u[bv], step_size)
        self._out = None
        if step_size != self._imp_h:  # the impedance of series branches depends on the step
            self._imp, self._imp_h = None, step_size
        self.time = current_time + step_size
        return True

    def internal_state(self):
        return {ax: self.nets[ax].state() for ax in AXES}

    def restore_internal_state(self, s):
        for ax in AXES:
            self.nets[ax].restore(s[ax])
        self._out = None
        self._imp = None
