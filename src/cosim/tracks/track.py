"""Track files, road profile generators and the distance-to-time track source.

Track CSV format (``cosim track`` writes it; any tool may)::

    # cosim track v1
    # description: ISO 8608 class C road, 20 m/s
    # generator: {"kind": "iso8608", "class": "C", "seed": 1, ...}
    distance [m],z [m]
    0.0,0.0
    0.05,0.00012
    ...

Lines starting with ``#`` are comments (``# key: value`` lines are kept as
metadata).  The first non-comment line is the header: ``name [unit]`` per
column, the first column ``distance [m]``, non-decreasing (a repeated
distance makes a jump; the value after the jump holds from that distance on).
Profiles are linear between rows.  Further columns are profiles by name
(``z`` vertical road height, and for rail later ``y``, ``cant`` …), in SI units.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim.errors import CosimError, clip
from cosim.files import read_text

# ISO 8608 Gd(n0) class means at n0 = 0.1 cycle/m [m³] (the 001 paper's Table 1 quotes 4x smaller values)
ISO8608_CLASSES = {c: 16e-6 * 4 ** i for i, c in enumerate("ABCDEFGH")}
ISO8608_N0 = 0.1


# rail geometry columns that may be absent: a straight, level track with nominal gauge
OPTIONAL_COLUMNS = ("curvature", "cant", "cl", "gauge")
# columns computed by the track source rather than read from the file
DERIVED_COLUMNS = {"speed": "forward speed V [m/s]",
                   "ay_frame": "lateral acceleration of the track frame V²·curvature − g·cant/rail_spacing [m/s²]"}
G_ACC = 9.80665


def _clip(text: str, n: int = 30) -> str:
    """At most ``n`` characters of a file's text in an error: enough to find it, not to leak the file."""
    return clip(text, n)


MAX_COLUMNS = 1000  # columns of a track file (each is a profile a consumer may read)
MAX_SAMPLES = 50_000_000  # points of a generated track (400 MB per column)


def samples(length: float, ds: float, what: str = "track") -> int:
    """The number of points of a ``length`` [m] track sampled every ``ds`` [m], refused (one line
    with the number) when it is not finite or above MAX_SAMPLES."""
    import math

    if not (math.isfinite(length) and length > 0 and math.isfinite(ds) and ds > 0):
        raise CosimError(f"{what}: length {length:g} m and spacing {ds:g} m must be finite and > 0")
    n = length / ds
    if n > MAX_SAMPLES:
        raise CosimError(f"{what}: {n:.3g} points ({length:g} m every {ds:g} m) is more than the "
                         f"{MAX_SAMPLES:.0e} a generated track may have; give a shorter length or duration, "
                         f"or a larger spacing")
    if n < 2:
        raise CosimError(f"{what}: {length:g} m every {ds:g} m is fewer than two spacings; give a longer length "
                         f"or a smaller spacing")
    return int(round(n))


@dataclass
class Track:
    distance: np.ndarray
    columns: dict[str, np.ndarray]
    units: dict[str, str] = field(default_factory=dict)
    metadata: dict[str, str] = field(default_factory=dict)
    path: Path | None = None
    ideal: bool = False  # a perfect straight track: every column is zero everywhere

    @classmethod
    def perfect(cls) -> "Track":
        """The ideal straight track (no file): every profile is zero at every distance."""
        return cls(np.array([-1e12, 1e12]), {}, {}, {}, Path("(ideal track)"), ideal=True)

    @property
    def length(self) -> float:
        return float(self.distance[-1] - self.distance[0])

    def sample(self, column: str, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Value and slope d/ds of ``column`` at distances ``s`` (linear between rows)."""
        s = np.asarray(s, dtype=float)
        if column not in self.columns:
            if self.ideal or column in OPTIONAL_COLUMNS:
                return np.zeros_like(s), np.zeros_like(s)  # absent geometry column: straight, level
        d, z = self.distance, self.columns[column]
        slopes = self.slopes(column)
        i = np.clip(np.searchsorted(d, s, side="right") - 1, 0, len(d) - 2)
        slope = slopes[i]
        at_end = s >= d[-1]
        value = np.where(at_end, z[-1], z[i] + slope * (s - d[i]))
        return value, np.where(at_end, 0.0, slope)

    def slopes(self, column: str) -> np.ndarray:
        """d/ds of ``column`` on each segment between rows (0 on a jump: a distance listed twice); made once."""
        cache = self.__dict__.setdefault("_slopes", {})
        if column not in cache:
            d, z = self.distance, self.columns[column]
            ds = np.diff(d)
            cache[column] = np.where(ds > 0, np.diff(z) / np.where(ds > 0, ds, 1.0), 0.0)
        return cache[column]

    def write(self, path, description: str = "", generator: dict | None = None, inputs=()) -> Path:
        """The track as a cosim track file (written whole, never onto one of ``inputs``)."""
        from cosim.files import writing

        path = Path(path)
        names = list(self.columns)
        with writing(path, inputs, "track") as tmp, open(tmp, "w") as f:
            f.write("# cosim track v1\n")
            if description:
                f.write(f"# description: {description}\n")
            if generator:
                f.write(f"# generator: {json.dumps(generator)}\n")
            f.write(",".join(["distance [m]"] + [f"{n} [{self.units.get(n, 'm')}]" for n in names]) + "\n")
            data = np.column_stack([self.distance] + [self.columns[n] for n in names])
            np.savetxt(f, data, delimiter=",", fmt="%.10g")
        return path


# accepted units per column (SI first) and their factor to SI; other columns: m or 1/m or rad
UNITS = {"m": 1.0, "mm": 1e-3, "1/m": 1.0, "1/km": 1e-3, "rad": 1.0, "mrad": 1e-3}
COLUMN_UNITS = {"distance": ("m",), "z": ("m", "mm"), "y": ("m", "mm"), "cl": ("m", "mm"),
                "gauge": ("m", "mm"), "cant": ("m", "mm"), "curvature": ("1/m", "1/km")}


def _header(path, header: list[str], row: int):
    """(names, SI units, factors) of a track header ``name [unit],…``; errors name the column by
    number, never echoing the file's text."""
    if len(header) > MAX_COLUMNS:
        raise CosimError(f"{path}: row {row}: {len(header)} columns; a track may have at most {MAX_COLUMNS}")
    names, units, factors = [], {}, []
    for j, h in enumerate(header):
        name, bracket, unit = h.partition("[")
        name, unit = name.strip(), unit.rstrip("]").strip()
        if not bracket or not unit or not name:
            raise CosimError(f"{path}: row {row}, column {j + 1}: expected a header 'name [unit]' such as "
                             f"'distance [m]' or 'z [mm]'")
        allowed = COLUMN_UNITS.get(name, tuple(UNITS))
        if unit not in allowed:
            raise CosimError(f"{path}: row {row}, column {j + 1} ({_clip(name, 20)!r}): unknown unit; expected "
                             f"one of {', '.join(allowed)}")
        if name in units:
            raise CosimError(f"{path}: row {row}, column {j + 1}: column {_clip(name, 20)!r} appears twice")
        names.append(name)
        factors.append(UNITS[unit])
        units[name] = {"mm": "m", "mrad": "rad", "1/km": "1/m"}.get(unit, unit)
    if names[0] != "distance":
        raise CosimError(f"{path}: row {row}, column 1: first column must be 'distance [m]'")
    return names, units, factors


def read(path) -> Track:
    """Read a track CSV; errors name the file, the row (file line) and the column (never more of
    the file's text than a column name)."""
    path = Path(path)
    text = read_text(path, "track file")
    meta, header, rows, lines = {}, None, [], []
    for lineno, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line:
            continue
        if line.startswith("#"):
            if ":" in line:
                k, v = line[1:].split(":", 1)
                meta[k.strip()] = v.strip()
            continue
        if header is None:
            header = [h.strip() for h in line.split(",")]
            names, units, factors = _header(path, header, lineno)
            header_line = lineno
            continue
        cells = line.split(",")
        if len(cells) != len(header):
            raise CosimError(f"{path}: row {lineno}: expected {len(header)} values (one per column of the "
                             f"header in row {header_line}), got {len(cells)}")
        row = []
        for j, x in enumerate(cells):
            try:
                row.append(float(x))
            except ValueError:
                raise CosimError(f"{path}: row {lineno}, column {_clip(header[j], 24)!r}: expected a "
                                 f"number") from None
        rows.append(row)
        lines.append(lineno)
    if header is None or len(rows) < 2:
        raise CosimError(f"{path}: expected a header 'distance [m],z [m],...' and at least two rows")
    data = np.array(rows) * np.array(factors)
    bad = ~np.isfinite(data)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise CosimError(f"{path}: row {lines[i]}, column {_clip(header[j], 24)!r}: expected a finite number, "
                         f"got {data[i, j]}")
    d = data[:, 0]
    if np.any(np.diff(d) < 0):
        k = int(np.argmax(np.diff(d) < 0)) + 1
        raise CosimError(f"{path}: row {lines[k]}, column {_clip(header[0], 24)!r}: distance must not decrease "
                         f"({d[k]:g} after {d[k - 1]:g})")
    return Track(d, {n: data[:, j + 1] for j, n in enumerate(names[1:])}, units, meta, path)


def require(track: Track, columns, where: str = "") -> None:
    """Error naming the file and the missing columns unless ``track`` has all ``columns``."""
    missing = [c for c in columns if c not in track.columns and not track.ideal]
    if missing:
        raise CosimError(f"{where or track.path}: track {track.path} has no column(s) {', '.join(missing)}; "
                         f"its columns are {', '.join(track.columns) or 'none'}")


class TrackSource:
    """Samples a track at each consumer's own distance s = start + offset + speed·t.

    Besides the file's columns an input may take a derived column (``DERIVED_COLUMNS``):
    ``speed`` (the forward speed, for contact FMUs) or ``ay_frame`` (the lateral
    acceleration of the track-following frame in curves, for bodies).
    """

    def __init__(self, track: Track, speed: float, start_distance: float, inputs, rail_spacing: float = 1.5):
        self.track, self.speed, self.start = track, float(speed), float(start_distance)
        self.rail_spacing = float(rail_spacing)
        self.inputs = list(inputs)
        for i, item in enumerate(self.inputs):
            ok = (item.column in track.columns or item.column in DERIVED_COLUMNS or track.ideal
                  or item.column in OPTIONAL_COLUMNS)
            if not ok:
                raise CosimError(f"{item.where.rsplit('.', 1)[0]}.column: track {track.path} has no column "
                                 f"{item.column!r}; its columns are {', '.join(track.columns)} "
                                 f"(derived: {', '.join(DERIVED_COLUMNS)})")

    def check_covers(self, t0: float, t1: float, where: str) -> None:
        d0, d1 = self.track.distance[0], self.track.distance[-1]
        for item in self.inputs:
            a = self.start + item.offset + self.speed * t0
            b = self.start + item.offset + self.speed * t1
            lo, hi = min(a, b), max(a, b)
            if lo < d0 - 1e-9 or hi > d1 + 1e-9:
                raise CosimError(f"{where}: track {self.track.path} covers {d0:g}–{d1:g} m but "
                                 f"{item.target} needs {lo:g}–{hi:g} m (speed {self.speed:g} m/s, "
                                 f"offset {item.offset:g} m, {t0:g}–{t1:g} s)")

    def breakpoints(self) -> list[float]:
        """Times [s] at which an input jumps: a distance listed twice in the track (a road step), at
        each input's own offset."""
        d = self.track.distance
        jumps = d[1:][np.diff(d) <= 0.0]
        if not len(jumps) or self.speed <= 0.0:
            return []
        return sorted({float(t) for item in self.inputs if item.column not in DERIVED_COLUMNS
                       for t in (jumps - self.start - item.offset) / self.speed})

    def _groups(self) -> list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]:
        """The inputs that sample a file's column, by column: (column, input indices, offsets [m],
        whether each is the rate); made once."""
        if getattr(self, "_by_column", None) is None:
            cols: dict[str, list[int]] = {}
            for k, item in enumerate(self.inputs):
                if item.column not in DERIVED_COLUMNS and item.column in self.track.columns:
                    cols.setdefault(item.column, []).append(k)
            self._by_column = [(c, np.array(ks), np.array([self.inputs[k].offset for k in ks], dtype=float),
                                np.array([self.inputs[k].quantity != "x" for k in ks])) for c, ks in cols.items()]
        return self._by_column

    def values(self, t: np.ndarray) -> np.ndarray:
        """Array (len(t), n_inputs) of the inputs' values at times ``t`` [s]."""
        t = np.asarray(t, dtype=float)
        out = np.zeros((len(t), len(self.inputs)))
        for column, ks, offsets, rate in self._groups():  # one lookup per column for all its inputs
            z, slope = self.track.sample(column, self.start + offsets[None, :] + self.speed * t[:, None])
            out[:, ks] = np.where(rate[None, :], self.speed * slope, z)
        for k, item in enumerate(self.inputs):  # the derived columns (an absent column is zero)
            if item.column == "speed":
                out[:, k] = self.speed if item.quantity == "x" else 0.0
            elif item.column == "ay_frame":
                s = self.start + item.offset + self.speed * t
                kappa, dk = self.track.sample("curvature", s)
                cant, dc = self.track.sample("cant", s)
                if item.quantity == "x":
                    out[:, k] = self.speed ** 2 * kappa - G_ACC * cant / self.rail_spacing
                else:
                    out[:, k] = self.speed * (self.speed ** 2 * dk - G_ACC * dc / self.rail_spacing)
        return out
