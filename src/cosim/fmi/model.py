"""What cosim knows of an FMU file before instantiating it: its variables and capabilities.

Read from modelDescription.xml with fmpy (FMI 2.0 or 3.0 co-simulation); output
dependencies (direct feedthrough) come from ModelStructure, so the coupling
plan can be built from model descriptions alone.

FMI 3.0 variables are given cosim's four signal types (Float32/Float64 are Real,
every Int/UInt an Integer) and keep their own in ``fmi_type``; an array is
expanded into one scalar per element named ``name[i]`` / ``name[i,j]`` (1-based,
row-major), all sharing the array's value reference.
"""
from __future__ import annotations

import math
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import fmpy
from fmpy import read_model_description

from cosim.errors import CosimError, shown


FMI3_TYPES = {"Float64": "Real", "Float32": "Real", "Int8": "Integer", "UInt8": "Integer", "Int16": "Integer",
              "UInt16": "Integer", "Int32": "Integer", "UInt32": "Integer", "Int64": "Integer",
              "UInt64": "Integer", "Boolean": "Boolean", "String": "String", "Enumeration": "Enumeration",
              "Binary": "Binary", "Clock": "Clock"}


# the integer range of each FMI integer type, [low, high] (FMI 2.0's Integer is 32-bit), and Float32's
INT_RANGE = {"Int8": (-2 ** 7, 2 ** 7 - 1), "UInt8": (0, 2 ** 8 - 1), "Int16": (-2 ** 15, 2 ** 15 - 1),
             "UInt16": (0, 2 ** 16 - 1), "Int32": (-2 ** 31, 2 ** 31 - 1), "UInt32": (0, 2 ** 32 - 1),
             "Int64": (-2 ** 63, 2 ** 63 - 1), "UInt64": (0, 2 ** 64 - 1), "Integer": (-2 ** 31, 2 ** 31 - 1)}
FLOAT32_MAX = 3.4028234663852886e38
EXACT = 2 ** 53  # integers cross cosim's float64 buffer exactly up to this magnitude


def _typed(vtype: str, start):
    """A start value as its Python type (fmpy may leave it as the XML text)."""
    if start is None or not isinstance(start, str):
        return start
    if vtype == "Boolean":
        return start.strip().lower() in ("true", "1")
    if vtype in ("Integer", "Enumeration"):
        return int(start)
    if vtype == "Real":
        return float(start)
    return start


MAX_MODEL_DESCRIPTION = 32 * 2**20  # [bytes] of an FMU's modelDescription.xml, unzipped
MAX_ELEMENTS = 100_000  # variables of an FMU 3.0, each array element counted


def _check_size(path: Path) -> None:
    """Refuse an FMU whose modelDescription.xml would unzip beyond MAX_MODEL_DESCRIPTION (before fmpy
    reads it whole)."""
    try:
        with zipfile.ZipFile(path) as z:
            size = z.getinfo("modelDescription.xml").file_size
    except (zipfile.BadZipFile, KeyError, OSError):
        return  # fmpy's reading says what is wrong
    if size > MAX_MODEL_DESCRIPTION:
        raise CosimError(f"{path}: its modelDescription.xml unzips to {size / 2**20:.0f} MiB, more than the "
                         f"{MAX_MODEL_DESCRIPTION / 2**20:.0f} MiB cosim reads")


def _elements(shape: tuple) -> list[str]:
    """Index suffixes of an array's elements, row-major and 1-based: ['[1]', '[2]'] or ['[1,1]', …]."""
    if 0 in shape:
        return []
    out = [""]
    for n in shape:
        out = [f"{o},{k}" if o else f"{k}" for o in out for k in range(1, n + 1)]
    return [f"[{o}]" for o in out]


def _number(text) -> float | None:
    try:
        return None if text is None else float(text)
    except (TypeError, ValueError):
        return None


@dataclass
class Variable:
    name: str
    vr: int
    type: str  # Real, Integer, Boolean, String
    causality: str
    variability: str
    start: object
    unit: str | None
    description: str | None
    depends_on: list[str] | None = None  # outputs: inputs read directly (None: unknown → all)
    min: float | None = None  # Real: the valid range the modelDescription declares
    max: float | None = None
    fmi_type: str = ""  # the FMI type (FMI 3.0: Float32, Int8, UInt64, …; FMI 2.0: as ``type``)
    element: int | None = None  # FMI 3.0 array element: its index in the flat (row-major) array
    size: int = 1  # elements of the array the variable belongs to


@dataclass
class FmuInfo:
    """What the orchestrator needs to know of an FMU file before instantiating it."""

    path: Path
    guid: str
    model_name: str
    identifier: str
    variables: dict[str, Variable]
    can_get_set_state: bool
    can_serialize_state: bool
    can_vary_step: bool = True  # canHandleVariableCommunicationStepSize
    model_description_xml: bytes = field(repr=False, default=b"")
    fmi_version: str = "2.0"
    arrays: dict[str, list[str]] = field(default_factory=dict)  # FMI 3.0 array name -> its element names
    shapes: dict[str, tuple] = field(default_factory=dict)  # FMI 3.0 array name -> its dimensions

    @classmethod
    def read(cls, path: Path) -> "FmuInfo":
        path = Path(path)
        if not path.exists():
            raise CosimError(f"FMU file {path} does not exist")
        if not (path.is_file() or path.is_dir()):  # a pipe would block, /dev/zero be read for ever
            raise CosimError(f"{path}: is not a regular file (a device, pipe or socket); expected an FMU")
        _check_size(path)
        try:
            md = read_model_description(str(path))
        except Exception as e:  # noqa: BLE001 - any unreadable archive is the user's file
            why = " ".join(str(e).split())  # fmpy's schema errors run over several lines
            raise CosimError(f"{path}: not a readable FMU ({why[:300]})") from None
        if md.fmiVersion not in ("2.0", "3.0"):
            raise CosimError(f"{path}: cosim runs FMI 2.0 and 3.0 co-simulation FMUs; this is FMI {md.fmiVersion}")
        if md.coSimulation is None:
            kinds = [k for k, i in (("model exchange", md.modelExchange),
                                    ("scheduled execution", getattr(md, "scheduledExecution", None))) if i]
            raise CosimError(f"{path}: this FMI {md.fmiVersion} FMU has no co-simulation interface "
                             f"({' and '.join(kinds) or 'none'} only); cosim runs co-simulation FMUs")
        three = md.fmiVersion == "3.0"
        variables, arrays, shapes = (_variables3(path, md) if three else (_variables2(md), {}, {}))
        inputs = [n for n, v in variables.items() if v.causality == "input"]
        by_name = {n: [n] for n in variables} | arrays
        for u in md.outputs:
            deps = u.dependencies
            depends = inputs if deps is None else [e for d in deps if d.causality == "input"
                                                   for e in by_name.get(d.name, [])]
            for e in by_name.get(u.variable.name, []):
                variables[e].depends_on = depends
        for v in variables.values():
            if v.causality == "output" and v.depends_on is None:
                v.depends_on = inputs
        cs = md.coSimulation
        with zipfile.ZipFile(path) as z:
            xml = z.read("modelDescription.xml")
        return cls(path, md.guid, md.modelName, cs.modelIdentifier, variables,
                   bool(cs.canGetAndSetFMUstate), bool(cs.canSerializeFMUstate),
                   bool(cs.canHandleVariableCommunicationStepSize), xml, md.fmiVersion, arrays, shapes)

    def check_binary(self) -> None:
        """The FMU must carry a shared library for this machine to run here (cosim does not compile
        source FMUs); checked when it is instantiated, so an SSP or layout can still be made."""
        with zipfile.ZipFile(self.path) as z:
            _check_binary(self.path, z.namelist(), self.fmi_version, self.identifier)

    def names(self, causality: str) -> list[str]:
        return [n for n, v in self.variables.items() if v.causality == causality]


def _variables2(md) -> dict[str, Variable]:
    return {v.name: Variable(v.name, v.valueReference, v.type, v.causality, v.variability,
                             _typed(v.type, v.start), getattr(v, "unit", None), v.description,
                             min=_number(getattr(v, "min", None)), max=_number(getattr(v, "max", None)),
                             fmi_type=v.type)
            for v in md.modelVariables}


def _variables3(path: Path, md) -> tuple[dict[str, Variable], dict[str, list[str]], dict[str, tuple]]:
    """FMI 3.0 variables in cosim's types, arrays expanded to their elements (names, shapes);
    clocks refused."""
    variables: dict[str, Variable] = {}
    arrays: dict[str, list[str]] = {}
    shapes: dict[str, tuple] = {}
    count = 0
    for v in md.modelVariables:
        if v.causality == "independent":
            continue
        count += math.prod(v.shape or ())
        if count > MAX_ELEMENTS or any(n > MAX_ELEMENTS for n in v.shape or ()):  # (a 0 makes the product 0)
            shape = " × ".join(map(str, v.shape or ())) or "1"
            raise CosimError(f"{path}: {v.name} ({shape}): the FMU's variables and array elements come to more "
                             f"than {MAX_ELEMENTS}; cosim handles each element as a signal")
        if v.type == "Clock" or getattr(v, "clocks", None):
            raise CosimError(f"{path}: {v.name} is {'a clock' if v.type == 'Clock' else 'clocked'}; clocks need "
                             f"event mode or scheduled execution, which cosim's fixed-step co-simulation does not use")
        kind = FMI3_TYPES.get(v.type, v.type)
        shape = tuple(v.shape or ())
        names = [v.name + e for e in _elements(shape)] if shape else [v.name]
        starts = _starts(path, v.name, v.start, kind, len(names))
        for k, n in enumerate(names):
            variables[n] = Variable(n, v.valueReference, kind, v.causality, v.variability, starts[k],
                                    getattr(v, "unit", None), v.description,
                                    min=_number(getattr(v, "min", None)), max=_number(getattr(v, "max", None)),
                                    fmi_type=v.type, element=k if shape else None, size=len(names))
        if shape:
            arrays[v.name], shapes[v.name] = names, shape
    return variables, arrays, shapes


def _starts(path: Path, name: str, start, kind: str, n: int) -> list:
    """An FMI 3.0 start attribute (one value, or an array's values separated by spaces) per element."""
    if start is None:
        return [None] * n
    if kind == "String" or not isinstance(start, str):
        return [start] * n
    parts = start.split()
    if len(parts) == 1 and n > 1:
        parts = parts * n  # one start value for every element
    if len(parts) != n:
        raise CosimError(f"{path}: {name} has {n} elements but {len(parts)} start values in its model description")
    try:
        return [_typed(kind, p) for p in parts]
    except ValueError:
        raise CosimError(f"{path}: {name}: start value {start!r} is not a {kind} value") from None


def _check_binary(path: Path, members: list[str], version: str, identifier: str) -> None:
    """The FMU must carry a shared library for this machine (cosim does not compile source FMUs)."""
    folder = fmpy.platform if version == "2.0" else fmpy.platform_tuple
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", identifier or ""):  # a C name (FMI 2.0 §2.2.1): never a path
        raise CosimError(f"{path}: modelIdentifier {shown(identifier)} is not a C identifier; the FMU's library "
                         f"must be binaries/{folder}/IDENTIFIER{fmpy.sharedLibraryExtension} inside it")
    library = f"binaries/{folder}/{identifier}{fmpy.sharedLibraryExtension}"
    if library in members:
        return
    found = sorted({m.split("/")[1] for m in members if m.startswith("binaries/") and m.count("/") >= 2 and
                    m.split("/")[1]})
    has = f"it has binaries for {', '.join(found)}" if found else "it has no binaries"
    raise CosimError(f"{path}: no {library} in the FMU: {has}, and cosim runs compiled FMUs for this "
                     f"machine ({folder}) only")


def flatten(value) -> list:
    """A nested list's elements in row order (a scalar: itself alone)."""
    return [y for x in value for y in flatten(x)] if isinstance(value, list) else [value]
