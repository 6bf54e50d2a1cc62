"""Test-rig motor: drives the moving terminal of a strut (the other terminal fixed) and reads
a load cell, like the strut test platforms of the 000 and 002 papers.

Ports (axis z): ``moving`` (outputs x/v/a of the actuator [m, m/s, m/s²], input F, the
strut's force on it [N]) and ``fixed`` (outputs zero motion, input F, the force on the
load cell).  Connect them to the strut's terminals, e.g. ``rig.fixed.z`` ↔ ``strut.top.z``
and ``rig.moving.z`` ↔ ``strut.bottom.z``.

``profile`` of the commanded displacement x_cmd [m] (``amplitude`` A):

* ``sine``: A sin(2π f t), ``frequency`` f [Hz];
* ``chirp``: A sin(φ(t)), frequency rising linearly from ``f0`` to ``f1`` [Hz] over ``duration`` [s],
  faded in and out over ``taper`` [s] (then at rest after ``duration``);
* ``multisine``: Σ A sin(2π f_k t + φ_k), ``frequencies`` "f1 f2 …" [Hz], phases random (``seed``);
* ``step``: A from ``t_step`` [s] on;
* ``file``: CSV ``file`` of ``time [s], x [m]`` rows (linear between rows).

Position servo: x'' = ω²(x_cmd − x) − 2ζω x' with ω = 2π·``bandwidth`` [Hz] and
``damping`` ζ, the load compensated by force feed-forward; the command is clipped to
±``stroke`` [m], and an actuator force beyond ±``force_limit`` [N] (moving mass ``m_a``
[kg]) saturates the motion.  Outputs ``x_cmd``, ``x``, ``load_cell`` [N] (the strut's force
on the fixed end along z: with the fixed end above, pushing the moving end up by x reads
+G·x, G the strut's dynamic stiffness; plus Gaussian noise ``noise`` [N] from ``seed``) and
``actuator_force`` [N].

The moving port takes the impedance of the strut (``moving.z.K/.C/.B``): over a step the
strut's force is F − K·(x − x_n) − C·(v − v_n) − B·a, which matters when the actuator
force saturates (the load then moves the actuator).
"""
import numpy as np

from cosim_kernel.integrators import rk4_second_order, substeps
from cosim_kernel.slave import PortSlave

MAX_FREQUENCIES = 1000  # of a multisine (each costs a sine per step)


class CosimRig(PortSlave):
    author = "cosim"
    description = "Strut test rig: position servo with profiles, stroke/force limits, load cell"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("profile", "sine", "sine | chirp | multisine | step | file")
        self.parameter("amplitude", 0.01, "displacement amplitude", "m")
        self.parameter("frequency", 2.0, "sine frequency", "Hz")
        self.parameter("f0", 0.5, "chirp start frequency", "Hz")
        self.parameter("f1", 15.0, "chirp end frequency", "Hz")
        self.parameter("duration", 20.0, "chirp duration", "s")
        self.parameter("taper", 0.0, "chirp fade-in and fade-out (sin² ramps)", "s")
        self.parameter("frequencies", "0.5 1 2 5 10", "multisine frequencies [Hz]")
        self.parameter("t_step", 0.0, "step time", "s")
        self.parameter("file", "", "CSV time [s], x [m] for profile 'file'")
        self.parameter("bandwidth", 200.0, "servo bandwidth", "Hz")
        self.parameter("damping", 0.9, "servo damping ratio")
        self.parameter("stroke", 0.1, "stroke limit (±)", "m")
        self.parameter("force_limit", 1e6, "actuator force limit (±)", "N")
        self.parameter("m_a", 5.0, "moving mass of the actuator", "kg")
        self.parameter("noise", 0.0, "load-cell noise (standard deviation)", "N")
        self.parameter("seed", 1, "seed of noise and multisine phases")
        self.limits(("frequency", "f0", "f1", "duration", "taper", "damping", "noise"), min=0.0)
        self.limits(("bandwidth", "stroke", "force_limit", "m_a"), min=0.0, strict=True)
        for port in ("moving", "fixed"):
            self.input(f"{port}.z.F", 0.0, "force on this side", "N")
        self.output("moving.z.x", lambda: self.x, (), "actuator displacement", "m")
        self.output("moving.z.v", lambda: self.v, (), "actuator velocity", "m/s")
        self.impedance_inputs("moving", ("z",))
        self.output("moving.z.a", self.acceleration, ("moving.z.F", "moving.z.B"), "actuator acceleration", "m/s2")
        for q in "xva":
            self.output(f"fixed.z.{q}", lambda: 0.0, (), "fixed terminal", {"x": "m", "v": "m/s", "a": "m/s2"}[q])
        self.output("x_cmd", lambda: self.command(self.time), (), "commanded displacement", "m")
        self.output("x", lambda: self.x, (), "achieved displacement", "m")
        self.output("load_cell", lambda: self.u["fixed.z.F"] + self.noise_now, ("fixed.z.F",),
                    "force of the strut on the fixed end along z, with noise", "N")
        self.output("actuator_force", lambda: self.f_act, (), "actuator force", "N")
        self.initialise()

    def initialise(self):
        p = self.p
        if p["profile"] not in ("sine", "chirp", "multisine", "step", "file"):
            raise ValueError(f"profile must be sine, chirp, multisine, step or file, got {p['profile']!r}")
        rng = np.random.default_rng(int(p["seed"]))
        if p["profile"] == "multisine" and len(str(p["frequencies"]).split()) > MAX_FREQUENCIES:
            raise ValueError(f"frequencies: {len(str(p['frequencies']).split())} given; a multisine takes at most "
                             f"{MAX_FREQUENCIES}")
        self.freqs = np.array([float(f) for f in str(p["frequencies"]).split()]) if p["profile"] == "multisine" \
            else np.zeros(0)
        self.phases = rng.uniform(0, 2 * np.pi, len(self.freqs))
        self.table = None
        if p["profile"] == "file":
            try:
                data = np.loadtxt(p["file"], delimiter=",", comments="#", skiprows=1, ndmin=2)
            except (OSError, ValueError) as e:
                raise ValueError(f"rig profile file {p['file']!r}: {e}") from None
            self.table = (np.ascontiguousarray(data[:, 0]), np.ascontiguousarray(data[:, 1]))  # np.interp copies strided views per call
        self.x = float(np.clip(self.command(self.time), -p["stroke"], p["stroke"])) if p["profile"] == "step" \
            and p["t_step"] <= self.time else 0.0
        self.v = 0.0
        self.f_act = 0.0
        self.noise_now = 0.0
        self.steps = 0

    def command(self, t: float) -> float:
        p = self.p
        A, prof = p["amplitude"], p["profile"]
        if prof == "sine":
            x = A * np.sin(2 * np.pi * p["frequency"] * t)
        elif prof == "chirp":
            T = max(p["duration"], 1e-12)
            tc = min(t, T)
            phase = 2 * np.pi * (p["f0"] * tc + 0.5 * (p["f1"] - p["f0"]) / T * tc * tc)
            if t > T:
                phase += 2 * np.pi * p["f1"] * (t - T)
            x = A * np.sin(phase)
            ramp = p["taper"]
            if ramp > 0:  # starts and ends at rest, so the record's spectrum has no edge terms
                x *= np.sin(0.5 * np.pi * min(1.0, max(0.0, tc / ramp), max(0.0, (T - tc) / ramp))) ** 2 \
                    if t <= T else 0.0
        elif prof == "multisine":
            x = A * float(np.sum(np.sin(2 * np.pi * self.freqs * t + self.phases)))
        elif prof == "step":
            x = A if t >= p["t_step"] else 0.0
        else:
            x = float(np.interp(t, self.table[0], self.table[1]))
        return float(np.clip(x, -p["stroke"], p["stroke"]))

    def acceleration(self) -> float:
        """The servo's acceleration now; when the actuator force saturates, what the limited force
        and the load give (so it depends on the load input: with an inerter on the rig, a
        saturating run is an algebraic loop for the implicit master)."""
        return self._limited(self.time, self.x, self.v, self.u["moving.z.F"], float(self.arrays["moving"][2]))[0]

    def _limited(self, t, x, v, load, B=0.0):
        """(acceleration, actuator force) of the servo law under the force limit; the load is
        ``load`` − B·a (B the strut's inertance)."""
        a = self._acc(x, v, t)
        fa = (self.p["m_a"] + B) * a - load
        if abs(fa) > self.p["force_limit"]:
            fa = np.sign(fa) * self.p["force_limit"]
            a = (fa + load) / (self.p["m_a"] + B)
        return a, fa

    def _acc(self, x, v, t):
        w = 2 * np.pi * self.p["bandwidth"]
        return w * w * (self.command(t) - x) - 2 * self.p["damping"] * w * v

    def do_step(self, current_time, step_size):
        # servo: RK4 sub-steps of at most 1/(50·bandwidth); the load is fed forward, so the motion
        # follows the servo law until the actuator force saturates
        p = self.p
        n = substeps(step_size, 1 / (50 * p["bandwidth"]), f"the servo of bandwidth {p['bandwidth']:g} Hz")
        dt = step_size / n
        F = self.u["moving.z.F"]
        K, C, B = (float(v) for v in self.arrays["moving"])
        x0, v0 = self.x, self.v
        load = lambda x, v: F - K * (x - x0) - C * (v - v0)  # noqa: E731 - the strut's force over the step
        t = current_time
        for _ in range(n):
            self.x, self.v = rk4_second_order(lambda tt, x, v: self._limited(tt, x, v, load(x, v), B)[0],
                                              t, self.x, self.v, dt)
            t += dt
        self.f_act = self._limited(t, self.x, self.v, load(self.x, self.v), B)[1]
        self.time = current_time + step_size
        self.steps += 1
        if p["noise"] > 0:  # one draw per step, reproducible after a state rollback
            self.noise_now = float(np.random.default_rng([int(p["seed"]), self.steps]).normal(0.0, p["noise"]))
        return True

    def internal_state(self):
        return {"x": self.x, "v": self.v, "f_act": self.f_act, "noise": self.noise_now, "steps": self.steps}

    def restore_internal_state(self, s):
        self.x, self.v, self.f_act = s["x"], s["v"], s["f_act"]
        self.noise_now, self.steps = s["noise"], s["steps"]
