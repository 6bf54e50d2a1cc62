"""Wheelset: lateral, vertical, roll and yaw (4 DOF), small angles.

Spin (rolling) is not a coordinate: the wheelset rolls at V/r0 and the
rail–wheel contact FMU turns its motion into creep forces.  Coordinates and
port kinematics: see ``cosim_kernel.rigid``.  Ports:

- ``l``, ``r``: axleboxes at y = ±b1, z = hp (axes x, y, z) for the primary
  suspension;
- ``cog`` (axes y, z, roll, yaw; moments in N·m): connect it to the contact
  FMU's ``wheelset`` terminal.

Defaults are the 002 paper's Table 2 (m_w 1117.9 kg, I_wx = I_wz 608.1 kg·m²,
b1 1 m).
"""
from cosim_kernel.rigid import RigidBodySlave


class CosimWheelset(RigidBodySlave):
    author = "cosim"
    description = "Wheelset, 4 DOF (y, z, roll, yaw) with axlebox ports and a contact port"
    DOF = ("y", "z", "roll", "yaw")
    INERTIA = {"y": ("m", 1117.9, "kg"), "z": ("m", 1117.9, "kg"), "roll": ("Ixx", 608.1, "kg.m2"),
               "yaw": ("Izz", 608.1, "kg.m2")}
    PARAMETERS = {"b1": (1.0, "half lateral spacing of the axleboxes / primary suspension"),
                  "hp": (0.0, "primary suspension above the axle")}
    PORTS = {"l": (("0", "b1", "hp"), "axlebox left"),
             "r": (("0", "-b1", "hp"), "axlebox right")}

    def __init__(self, **kwargs):
        # the script must define a function of its own: with none, pythonfmu 0.7.0 loses the
        # script's namespace after the first instance (the next fails: "module has no attribute")
        super().__init__(**kwargs)
