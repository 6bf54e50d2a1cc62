"""The 002 paper's suspension designs, as printed, and the ``--layout``/``--design`` grammar that picks them.

A design gives each of the six suspension locations (``px`` … ``sz``: primary/secondary, axis x/y/z,
002 Fig. 1) a :class:`Unit`; a location it leaves out keeps the Table 2 default (S1: spring
K and damper C).  Springs are never changed: the paper fixes them and designs the rest.

``--layout`` takes
- ``S1`` (Table 2 defaults), ``S2``, ``MS1`` (002 Table 4, all six locations);
- a printed design by name: ``S1-T4`` (Table 4's optimised dampers), ``S2-T5``, ``MS1-T5`` (Table 5);
- ``LAYOUT@Q_LOC`` items joined by ``+``: the layout at that location with the values the paper
  prints for it (Table 3's S2 at Q_py, Q_pz, Q_sx, Q_sz; MS1 at any location), S1 elsewhere, e.g.
  ``S2@Q_sx`` or ``S2@Q_pz+MS1@Q_sy``.
``--design FILE`` takes a JSON object ``{"Q_sx": {"layout": "S2", "c": 1e5, "b": 5000}, …}`` for the
cells the paper leaves blank (layouts S1, S2, S3, MS1–MS4; values in SI units).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from cosim.errors import CosimError
from cosim import schema

LOCATIONS = ("px", "py", "pz", "sx", "sy", "sz")
KMH = 3.6  # km/h per m/s


@dataclass(frozen=True)
class Unit:
    """One location's element besides its spring: a network layout (S1 c, S2 c || b, S3 b in series
    with c) or a mechatronic unit (MS1–MS4: c_m [Ns/m], b_m [kg], Z_e ``tf: num / den`` [Ω], and
    the layout's own b [kg] and c [Ns/m])."""

    layout: str
    c: float = 0.0
    b: float = 0.0
    c_m: float = 0.0
    b_m: float = 0.0
    z_e: str | None = None

    @property
    def mechatronic(self) -> bool:
        return self.layout.startswith("MS")


@dataclass(frozen=True)
class Design:
    """Units by location and what the paper reports for the car (V_cr [km/h], J0 [s], J1)."""

    name: str
    units: dict = field(default_factory=dict)
    source: str = ""
    v_cr_kmh: float | None = None
    j0: float | None = None
    j1: float | None = None


def _s2(c, b):
    return Unit("S2", c=c, b=b)


def _ms1(c_m, b_m, tf):
    return Unit("MS1", c_m=c_m, b_m=b_m, z_e=f"tf: {tf}")


# Table 3 row S1: the paper's S1 at each location with its damper optimised (values not printed) [km/h]
TABLE3_S1_KMH = {"px": 325.0, "py": 300.0, "pz": 304.0, "sx": 304.0, "sy": 342.0, "sz": 319.0}
# Table 3, the printed cells: S2 at Q_py, Q_pz, Q_sx, Q_sz and MS1 at every location
TABLE3 = {
    ("S2", "py"): (_s2(0.0, 1600.0), 324.0), ("S2", "pz"): (_s2(4600.0, 2600.0), 353.0),
    ("S2", "sx"): (_s2(1e5, 5000.0), 385.0), ("S2", "sz"): (_s2(0.0, 3600.0), 388.0),
    ("MS1", "px"): (_ms1(0.0, 0.0, "3.522e6 2.382e6 4.887e6 / 1 9.972e6 6.744e6"), 347.0),
    ("MS1", "py"): (_ms1(259.0, 1559.0, "5.199e6 5.432e6 6.495e6 / 1 1.562e5 2601"), 326.0),
    ("MS1", "pz"): (_ms1(5616.0, 2512.0, "5.531e6 1.133e6 2.949e6 / 1 1.359e4 2780"), 356.0),
    ("MS1", "sx"): (_ms1(83345.0, 4999.0, "1 9.724e6 2.498e6 / 2.477e5 6.389e4 4.472e6"), 414.0),
    ("MS1", "sy"): (_ms1(7557.0, 7.0, "180.917 1.699e6 5.040e4 / 1 1.054e3 9.891e6"), 596.0),  # eq. 3's Z_e
    ("MS1", "sz"): (_ms1(519.0, 3474.0, "1.251e5 1.218e6 7.36e6 / 1 2.998e4 2.918e5"), 395.0),
}
DESIGNS = {
    "S1": Design("S1", {}, "002 Table 2 defaults (S1 at all six locations)"),
    "S1-T4": Design("S1-T4", {loc: Unit("S1", c=c) for loc, c in zip(
        LOCATIONS, (0.0, 2403.0, 1e5, 1e5, 19937.0, 1e5))}, "002 Table 4, S1", 1413.0),
    "S2": Design("S2", {loc: _s2(c, b) for loc, (c, b) in zip(LOCATIONS, (
        (450.0, 81.0), (3738.0, 971.0), (1e5, 5000.0), (1e5, 0.0), (13851.0, 0.0), (1e5, 5000.0)))},
        "002 Table 4, S2", 2846.0),
    "MS1": Design("MS1", {loc: _ms1(c_m, b_m, tf) for loc, (c_m, b_m, tf) in zip(LOCATIONS, (
        (111.2, 0.4, "4.335e5 1.064e6 3.222e5 / 1 2.034e6 3.698e6"),
        (47.4, 1628.8, "985.579 532.446 2.158e6 / 1 1.78e5 9.784e4"),
        (99987.9, 4999.5, "1397.327 4.786e4 1.308e7 / 1 3.47e5 1.184e7"),
        (99563.7, 0.0, "190.294 158.817 1.676e6 / 1 7.76e5 6.56e5"),
        (8.8, 4.7, "2.337e4 9.938e5 5.456e6 / 1 5.521e4 2.058e6"),
        (99670.5, 4999.9, "1.605e5 2.176e6 5.989e6 / 1 4.925e4 4.32e5")))}, "002 Table 4, MS1", 3754.0),
    "S2-T5": Design("S2-T5", {loc: _s2(c, b) for loc, (c, b) in zip(LOCATIONS, (
        (2834.0, 0.4), (627.0, 632.0), (18467.0, 2207.0), (99289.0, 4991.0), (5463.0, 22.0), (902.0, 296.0)))},
        "002 Table 5, S2", 606.0, 9.7802, 7.1107),
    "MS1-T5": Design("MS1-T5", {loc: _ms1(c_m, b_m, tf) for loc, (c_m, b_m, tf) in zip(LOCATIONS, (
        (8182.7, 139.8, "2.983e7 3.072e7 6.090e7 / 1 7.607e7 7.165e7"),
        (95853.8, 224.8, "3.469e7 8.647e7 6.120e7 / 1 9.686e7 9.996e7"),
        (97248.2, 49.5, "8.707e7 8.831e7 4.703e6 / 1 9.862e7 9.999e7"),
        (99417.9, 634.1, "2.725e7 1.987e7 8.269e6 / 1 9.909e7 7.219e7"),
        (9362.4, 9.6, "9.548e6 2.639e7 1.606e7 / 1 2.674e7 4.186e7"),
        (95693.1, 2724.0, "7.251e6 1.838e7 7.179e6 / 1 6.448e7 6.148e7")))}, "002 Table 5, MS1", 1675.0, 3.1969, 3.0523),
}
LAYOUTS = ("S1", "S2", "S3", "MS1", "MS2", "MS3", "MS4")


def _location(text: str, where: str) -> str:
    loc = text[2:] if text.startswith("Q_") else text
    if loc not in LOCATIONS:
        raise CosimError(f"{where}: unknown location {text!r}; expected one of "
                         f"{', '.join('Q_' + x for x in LOCATIONS)}")
    return loc


def parse_layout(text: str) -> Design:
    """A design from ``--layout`` (see the module docstring)."""
    if text in DESIGNS:
        return DESIGNS[text]
    units, paper = {}, None
    for item in text.split("+"):
        layout, at, where = item.partition("@")
        if not at:
            raise CosimError(f"--layout {text!r}: expected one of {', '.join(DESIGNS)} or LAYOUT@Q_LOC "
                             f"items joined by '+' (e.g. S2@Q_sx)")
        loc = _location(where, f"--layout {text!r}")
        if (layout, loc) not in TABLE3:
            printed = ", ".join(f"{lay}@Q_{x}" for lay, x in TABLE3)
            raise CosimError(f"--layout {text!r}: the paper prints no values for {layout} at Q_{loc} "
                             f"(printed: {printed}); give them in a --design file")
        units[loc], paper = TABLE3[(layout, loc)]
    single = len(units) == 1
    return Design(text, units, "002 Table 3 and its text" + ("" if single else " (combined)"),
                  paper if single else None)


def read_design(path) -> Design:
    """A design from a ``--design`` JSON file, each location checked (one line naming what is wrong)."""
    path = Path(path)
    from cosim.files import read_json

    raw = read_json(path, "design file")
    if not isinstance(raw, dict):
        raise CosimError(f"{path}: expected an object of locations, e.g. {{\"Q_sx\": {{\"layout\": \"S2\", "
                         f"\"c\": 1e5, \"b\": 5000}}}}")
    units = {}
    for key, spec in raw.items():
        if key == "description":
            continue
        where = f"{path}: {key}"
        loc = _location(key, f"{path}")
        if not isinstance(spec, dict) or spec.get("layout") not in LAYOUTS:
            raise CosimError(f"{where}.layout: expected one of {', '.join(LAYOUTS)}")
        allowed = {"layout", "c"} | ({"b"} if spec["layout"] != "S1" else set()) \
            | ({"c_m", "b_m", "z_e"} if spec["layout"].startswith("MS") else set())
        extra = set(spec) - allowed
        if extra:
            raise CosimError(schema.unknown_keys(f"{where} ({spec['layout']})", extra, allowed))
        values = {}
        for k in allowed - {"layout", "z_e"}:
            v = spec.get(k, 0.0)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or v < 0:
                raise CosimError(f"{where}.{k}: expected a number >= 0, got {v!r}")
            values[k] = float(v)
        z_e = spec.get("z_e")
        if spec["layout"].startswith("MS"):
            if not isinstance(z_e, str) or "/" not in z_e:
                raise CosimError(f"{where}.z_e: expected the circuit as 'num / den' coefficients, highest "
                                 f"power first, e.g. \"180.917 1.699e6 5.04e4 / 1 1054 9.891e6\"")
            z_e = z_e if z_e.startswith("tf:") else f"tf: {z_e}"
        units[loc] = Unit(spec["layout"], z_e=z_e, **values)
    return Design(path.stem, units, str(raw.get("description", path.name)))
