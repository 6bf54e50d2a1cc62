"""Rail car body: lateral, vertical, roll, pitch and yaw (5 DOF), small angles.

Coordinates and port kinematics: see ``cosim_kernel.rigid`` (x forward, y left,
z up; perturbations in the track-following frame).  Ports, each with axes
x, y, z (outputs ``.x/.v/.a`` [m, m/s, m/s²], input ``.F`` [N]):

- ``s1l``, ``s1r``, ``s2l``, ``s2r``: secondary suspension above bogie 1 (front,
  x = +Lc) and bogie 2 (rear, x = −Lc), left/right at y = ±b2, z = −hcs;
- ``front_k``, ``front_c``, ``rear_k``, ``rear_c``: inter-car coupler spring and
  damper at x = ±Le, heights hk and hc above the centre of gravity (002 paper
  Fig. 4: 0.75 m and 1.5 m);
- ``floor1``, ``floor2``: floor level above the bogie centres (x = ±Lc, z = hf),
  where ride comfort is measured (003 paper §3.1).

Defaults are the 002 paper's Table 2 (m_c 8041.3 kg, I_cx 31,931, I_cy
386,009, I_cz 357,603 kg·m², b2 1.29 m, h_S − h_T = 0.73 m).  The paper prints
no bogie-centre distance or car length: Lc = 9.5 m is the Manchester benchmark
vehicle's, Le = 12.5 m a 25 m car.
"""
from cosim_kernel.rigid import RigidBodySlave


class CosimCarbody(RigidBodySlave):
    author = "cosim"
    description = "Rail car body, 5 DOF (y, z, roll, pitch, yaw) with secondary, coupler and floor ports"
    DOF = ("y", "z", "roll", "pitch", "yaw")
    INERTIA = {"y": ("m", 8041.3, "kg"), "z": ("m", 8041.3, "kg"), "roll": ("Ixx", 31931.0, "kg.m2"),
               "pitch": ("Iyy", 386009.0, "kg.m2"), "yaw": ("Izz", 357603.0, "kg.m2")}
    PARAMETERS = {"Lc": (9.5, "half distance between bogie centres"),
                  "b2": (1.29, "half lateral spacing of the secondary suspension"),
                  "hcs": (0.73, "secondary suspension below the centre of gravity"),
                  "Le": (12.5, "centre of gravity to the coupler"),
                  "hk": (0.75, "coupler spring above the centre of gravity"),
                  "hc": (1.5, "coupler damper above the centre of gravity"),
                  "hf": (-0.6, "floor level relative to the centre of gravity")}
    PORTS = {"s1l": (("Lc", "b2", "-hcs"), "secondary, bogie 1 left"),
             "s1r": (("Lc", "-b2", "-hcs"), "secondary, bogie 1 right"),
             "s2l": (("-Lc", "b2", "-hcs"), "secondary, bogie 2 left"),
             "s2r": (("-Lc", "-b2", "-hcs"), "secondary, bogie 2 right"),
             "front_k": (("Le", "0", "hk"), "front coupler spring"),
             "front_c": (("Le", "0", "hc"), "front coupler damper"),
             "rear_k": (("-Le", "0", "hk"), "rear coupler spring"),
             "rear_c": (("-Le", "0", "hc"), "rear coupler damper"),
             "floor1": (("Lc", "0", "hf"), "floor above bogie 1"),
             "floor2": (("-Lc", "0", "hf"), "floor above bogie 2")}

    def __init__(self, **kwargs):
        # the script must define a function of its own: with none, pythonfmu 0.7.0 loses the
        # script's namespace after the first instance (the next fails: "module has no attribute")
        super().__init__(**kwargs)
