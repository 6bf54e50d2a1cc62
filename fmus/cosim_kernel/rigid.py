"""Small-angle rigid bodies of a rail vehicle: car body, bogie frame, wheelset.

Generalised coordinates, a subset of ``DOFS`` = (y, z, roll, pitch, yaw)
[m, m, rad, rad, rad]: lateral and vertical displacement of the centre of
gravity and the rotations about x (forward), y (left) and z (up), all
perturbations in the track-following frame (no longitudinal motion: the
vehicle runs at constant speed).

An attachment point ``r = (px, py, pz)`` [m] from the centre of gravity moves,
to first order in the angles,

    ux = pitch·pz − yaw·py
    uy = y + yaw·px − roll·pz
    uz = z + roll·py − pitch·px

so ``u = J q`` with a constant 3×5 Jacobian, and a force F at the point adds
``Jᵀ F`` to the generalised forces (force and moment r × F).  The same holds
for velocities and accelerations.  A body also has a port ``cog`` whose axes
are its own coordinates (``cog.yaw.x`` is the yaw angle, ``cog.yaw.F`` a yaw
moment [N·m]).

Impedance: every port axis takes the stiffness, damping and inertance of what is
attached there (``<port>.<ax>.K/.C/.B``), and ``cog`` full matrices over the body's
coordinates (``cog.y.K_yaw``: the lateral force's stiffness on yaw, as creep gives).
They map to the coordinates as Jᵀ·K·J, and over a step the body integrates
(M + B_q) q'' + C_q q' + K_q q = Q + K_q q_n + C_q q'_n exactly (Q the generalised
force of its inputs, q_n, q'_n its motion at the step's start).
"""
from __future__ import annotations

import numpy as np

from . import impedance as imp
from .integrators import LinearStep
from .slave import PortSlave

DOFS = ("y", "z", "roll", "pitch", "yaw")
AXES = ("x", "y", "z")
ANGLE = {"y": False, "z": False, "roll": True, "pitch": True, "yaw": True}


def jacobian(p) -> np.ndarray:
    """3×5 map from (y, z, roll, pitch, yaw) to the (x, y, z) displacement of point p [m]."""
    px, py, pz = (float(c) for c in p)
    return np.array([[0.0, 0.0, 0.0, pz, -py],
                     [1.0, 0.0, -pz, 0.0, px],
                     [0.0, 1.0, py, -px, 0.0]])


class RigidBodySlave(PortSlave):
    """Base slave of a rigid body with named attachment ports.

    Subclasses set ``DOF`` (the coordinates it has, a subset of ``DOFS``),
    ``INERTIA`` (dof -> (parameter name, default, unit)), ``PORTS``
    (port -> ((x, y, z) parameter expressions), description) and
    ``PARAMETERS`` (geometry name -> (default, description)).  A port position is
    given by three expressions over the geometry parameters, e.g.
    ``("L1", "b1", "0")`` or ``("-Lc", "-b2", "-hcs")``.
    """

    DOF: tuple = DOFS
    INERTIA: dict = {}
    PARAMETERS: dict = {}
    PORTS: dict = {}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for dof, (name, default, unit) in self.INERTIA.items():
            if name not in self.p:
                self.parameter(name, float(default), "mass" if unit == "kg" else f"moment of inertia ({dof})", unit)
        for name, (default, text) in self.PARAMETERS.items():
            self.parameter(name, float(default), text, "m")
        for dof in self.DOF:
            unit = "rad" if ANGLE[dof] else "m"
            self.parameter(f"{dof}0", 0.0, f"initial {dof}", unit)
            self.parameter(f"{dof}_v0", 0.0, f"initial {dof} rate", unit + "/s")
        self.parameter("ay_frame_on", True, "apply the input ay_frame (curving) as -m·ay_frame laterally")
        self.limits({name for name, _, _ in self.INERTIA.values()}, min=0.0, strict=True)
        self.n = len(self.DOF)
        self.q = np.zeros(self.n)
        self.qd = np.zeros(self.n)
        self._qdd = None
        self._force_names = []
        self.input("ay_frame", 0.0, "lateral acceleration of the track frame (V²κ − g·cant/2e)", "m/s2")
        self._force_names.append("ay_frame")
        # the forces live in one array (cog's, then the ports' stacked): fmi2SetReal writes them with
        # one numpy assignment and the generalised force is one product
        self.arrays["forces"] = forces = np.zeros(self.n + 3 * len(self.PORTS))
        for k, dof in enumerate(self.DOF):
            unit = "N.m" if ANGLE[dof] else "N"
            self.array_input(f"cog.{dof}.F", forces, k, f"generalised force on {dof}", unit)
            self._force_names.append(f"cog.{dof}.F")
        for k, port in enumerate(self.PORTS):
            for i, ax in enumerate(AXES):
                self.array_input(f"{port}.{ax}.F", forces, self.n + 3 * k + i, f"force on the body at {port}, axis {ax}",
                                 "N")
                self._force_names.append(f"{port}.{ax}.F")
        self._impedance_inputs()
        deps = tuple(self._force_names) + tuple(self._inertance_names)
        # two output vectors: the state's (q, q', then the ports' x, v) and the accelerations' (q'', then
        # the ports' a), so a read of state outputs or of accelerations is one gather
        n, m = self.n, 3 * len(self.PORTS)
        state, accel = self.state_outputs, self.acceleration_outputs
        for k, dof in enumerate(self.DOF):
            unit = "rad" if ANGLE[dof] else "m"
            self.array_output(f"cog.{dof}.x", state, k, (), f"{dof}", unit)
            self.array_output(f"cog.{dof}.v", state, n + k, (), f"{dof} rate", unit + "/s")
            self.array_output(f"cog.{dof}.a", accel, k, deps, f"{dof} acceleration", unit + "/s2")
        for k, (port, (expr, text)) in enumerate(self.PORTS.items()):
            for i, ax in enumerate(AXES):
                r = 3 * k + i  # row of the stacked port Jacobian
                self.array_output(f"{port}.{ax}.x", state, 2 * n + r, (), f"{text}: {ax}", "m")
                self.array_output(f"{port}.{ax}.v", state, 2 * n + m + r, (), f"{text}: {ax} rate", "m/s")
                self.array_output(f"{port}.{ax}.a", accel, n + r, deps, f"{text}: {ax} acceleration", "m/s2")
        self.initialise()

    def _impedance_inputs(self) -> None:
        """Port impedance inputs in one array (port, axis, kind), cog's in another (diagonal, pairs)."""
        ports = list(self.PORTS)
        self.arrays["ports"] = arr = np.zeros(9 * len(ports))
        self._inertance_names = []
        for k, port in enumerate(ports):
            for i, ax in enumerate(AXES):
                for q, kind in enumerate(imp.KINDS):
                    name = f"{port}.{ax}.{kind}"
                    self.array_input(name, arr, 9 * k + 3 * i + q, f"{kind} of the attachments at {port}, {ax}",
                                     imp.UNITS[kind])
                    if kind == "B":
                        self._inertance_names.append(name)
        pairs = [(a, b) for a in self.DOF for b in self.DOF if a != b]
        self._cog_entries = self.impedance_inputs("cog", self.DOF, pairs)
        self._inertance_names += [f"cog.{d}.B" for d in self.DOF]
        n = len(self.DOF)
        idx = {d: i for i, d in enumerate(self.DOF)}
        # positions of the cog entries in the (3, n, n) stack of K, C, B matrices
        self._cog_flat = np.array([imp.KINDS.index(kind) * n * n + idx[a] * n + idx[b]
                                   for kind, a, b in self._cog_entries], dtype=int)
        self._imp_seen = None
        self.stepper = LinearStep(n)

    def _effective(self):
        """(M_q, C_q, K_q) with the impedance of every attachment, recomputed when an input changed."""
        ports, cog = self.arrays["ports"], self.arrays["cog"]
        seen = ports.tobytes() + cog.tobytes()
        if seen == self._imp_seen:
            return self._eff
        n = len(self.DOF)
        stack = np.zeros(3 * n * n)
        stack[self._cog_flat] = cog
        Kc, Cc, Bc = stack.reshape(3, n, n)
        per = ports.reshape(-1, 3)  # rows: stacked port axes; columns K, C, B
        J, JT = self._J, self._JT
        M = np.diag(self.M) + JT @ (per[:, 2:3] * J) + Bc
        C = JT @ (per[:, 1:2] * J) + Cc
        K = JT @ (per[:, 0:1] * J) + Kc
        stiff = bool(np.any(C) or np.any(K))
        diagonal = not (np.any(per[:, 2]) or np.any(Bc))
        self._eff = (M, C, K, stiff, diagonal)
        self._Minv = None if diagonal else np.linalg.inv(M)
        self._imp_seen = seen
        self._step_h = None
        return self._eff

    # -- geometry ------------------------------------------------------------
    def _value(self, expr: str) -> float:
        expr = expr.strip()
        sign = -1.0 if expr.startswith("-") else 1.0
        name = expr.lstrip("+-").strip()
        try:
            return sign * float(name)
        except ValueError:
            return sign * float(self.p[name])

    def port_position(self, port: str) -> tuple[float, float, float]:
        """(x, y, z) of ``port`` from the centre of gravity [m]."""
        return tuple(self._value(e) for e in self.PORTS[port][0])

    def initialise(self):
        cols = [DOFS.index(d) for d in self.DOF]
        blocks = [jacobian(self.port_position(port))[:, cols] for port in self.PORTS]
        self._J = np.vstack(blocks) if blocks else np.zeros((0, len(cols)))  # (3·ports, dofs)
        self._JT = self._J.T.copy()
        self._G = np.hstack([np.eye(len(cols)), self._JT])  # generalised force = G · forces
        self._y = self.DOF.index("y") if "y" in self.DOF else None
        masses = []
        for dof in self.DOF:
            name = self.INERTIA[dof][0]
            v = float(self.p[name])
            if not v > 0.0:
                raise ValueError(f"{name} must be > 0, got {v}")
            masses.append(v)
        self.M = np.array(masses)
        self._imp_seen = None
        self.q = np.array([float(self.p[f"{d}0"]) for d in self.DOF])
        self.qd = np.array([float(self.p[f"{d}_v0"]) for d in self.DOF])
        self._invalidate()

    def _invalidate(self, kinematics: bool = True) -> None:
        self._qdd = self._accel = None
        if kinematics:
            self._state = None

    def state_outputs(self) -> np.ndarray:
        """(q, q', port x, port v) stacked [m, rad, m/s, rad/s], computed once per state."""
        out = self._state
        if out is None:
            q, qd, J = self.q, self.qd, self._J
            out = self._state = np.concatenate([q, qd, J @ q, J @ qd])
        return out

    def acceleration_outputs(self) -> np.ndarray:
        """(q'', port a) stacked [m/s², rad/s²], computed once per state and inputs."""
        out = self._accel
        if out is None:
            a = self.qdd()
            out = self._accel = np.concatenate([a, self._J @ a])
        return out

    # -- dynamics ------------------------------------------------------------
    def set_real(self, vrs, values):
        super().set_real(vrs, values)
        self._invalidate(kinematics=False)

    def generalised_force(self) -> np.ndarray:
        Q = self._G @ self.arrays["forces"]
        y = self._y
        if y is not None and self.p["ay_frame_on"]:
            Q[y] -= self.M[y] * self.u["ay_frame"]
        return Q

    def qdd(self) -> np.ndarray:
        if self._qdd is None:
            _, _, _, _, diagonal = self._effective()
            Q = self.generalised_force()
            self._qdd = Q / self.M if diagonal else self._Minv @ Q
        return self._qdd

    def do_step(self, current_time, step_size):
        self._effective()  # a change of the attachments' impedance drops the step maps
        if self._step_h != step_size:
            self._step_maps(step_size)
        ay = self.u["ay_frame"] if self.p["ay_frame_on"] else 0.0
        z = self._W @ np.concatenate((self.q, self.qd, self.arrays["forces"], (ay,)))  # numpy calls cost ~1 µs
        n = self.n
        self.q, self.qd = z[:n], z[n:]
        self._invalidate()
        self.time = current_time + step_size
        return True

    def _step_maps(self, h: float) -> None:
        """The step as (q, q')_end = W·(q, q', forces, ay_frame) = A·(q, q') + B·forces + w·ay_frame,
        exact for forces held over it: with the attachments' impedance (K, C) the linear system's
        exact step, without it the held acceleration's."""
        M, C, K, stiff, _ = self._effective()
        n = self.n
        if stiff:
            self.stepper.set(M, C, K, h)
            A, B = self.stepper.folded(K, C, self._G)
            gam = self.stepper.gam
        else:
            Minv = np.linalg.inv(M)
            gam = np.vstack([0.5 * h * h * Minv, h * Minv])
            A = np.block([[np.eye(n), h * np.eye(n)], [np.zeros((n, n)), np.eye(n)]])
            B = gam @ self._G
        y = self._y
        w = np.zeros((2 * n, 1)) if y is None else -self.M[y] * gam[:, y:y + 1]
        self._W = np.hstack([A, B, w])
        self._step_h = h

    def internal_state(self):
        return {"q": self.q.copy(), "qd": self.qd.copy()}

    def restore_internal_state(self, s):
        self.q = np.array(s["q"], dtype=float)
        self.qd = np.array(s["qd"], dtype=float)
        self._invalidate()
