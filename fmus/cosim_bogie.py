"""Bogie frame: lateral, vertical, roll, pitch and yaw (5 DOF), small angles.

Coordinates and port kinematics: see ``cosim_kernel.rigid``.  Ports, each
with axes x, y, z:

- ``sl``, ``sr``: secondary suspension (to the car body) at y = ±b2, z = hs;
- ``p1l``, ``p1r``, ``p2l``, ``p2r``: primary suspension to wheelset 1 (front,
  x = +L1) and wheelset 2 (rear, x = −L1), at y = ±b1, z = hp.

Defaults are the 002 paper's Table 2 (m_t 350.26 kg, I_tx 118, I_ty 668,
I_tz 784 kg·m², b1 1 m, b2 1.29 m, L1 1.39 m taken as the half wheelbase,
h_T 0.47 m: the bogie's centre of gravity is taken at axle height, so the
primary springs are at hp = 0 and the secondary at hs = h_T).
"""
from cosim_kernel.rigid import RigidBodySlave


class CosimBogie(RigidBodySlave):
    author = "cosim"
    description = "Bogie frame, 5 DOF (y, z, roll, pitch, yaw) with secondary and primary suspension ports"
    DOF = ("y", "z", "roll", "pitch", "yaw")
    INERTIA = {"y": ("m", 350.26, "kg"), "z": ("m", 350.26, "kg"), "roll": ("Ixx", 118.0, "kg.m2"),
               "pitch": ("Iyy", 668.0, "kg.m2"), "yaw": ("Izz", 784.0, "kg.m2")}
    PARAMETERS = {"L1": (1.39, "half wheelbase"),
                  "b1": (1.0, "half lateral spacing of the primary suspension"),
                  "b2": (1.29, "half lateral spacing of the secondary suspension"),
                  "hs": (0.47, "secondary suspension above the centre of gravity"),
                  "hp": (0.0, "primary suspension above the centre of gravity")}
    PORTS = {"sl": (("0", "b2", "hs"), "secondary left"),
             "sr": (("0", "-b2", "hs"), "secondary right"),
             "p1l": (("L1", "b1", "hp"), "primary, wheelset 1 left"),
             "p1r": (("L1", "-b1", "hp"), "primary, wheelset 1 right"),
             "p2l": (("-L1", "b1", "hp"), "primary, wheelset 2 left"),
             "p2r": (("-L1", "-b1", "hp"), "primary, wheelset 2 right")}

    def __init__(self, **kwargs):
        # the script must define a function of its own: with none, pythonfmu 0.7.0 loses the
        # script's namespace after the first instance (the next fails: "module has no attribute")
        super().__init__(**kwargs)
