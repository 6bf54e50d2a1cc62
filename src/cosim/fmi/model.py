"""What cosim knows of an FMU file before instantiating it: its variables and capabilities.

Read from modelDescription.xml with fmpy (FMI 2.0 co-simulation); output
dependencies (direct feedthrough) come from ModelStructure, so the coupling
plan can be built from model descriptions alone.
"""
from __future__ import annotations

import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from fmpy import read_model_description

from cosim.errors import CosimError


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

    @classmethod
    def read(cls, path: Path) -> "FmuInfo":
        path = Path(path)
        if not path.exists():
            raise CosimError(f"FMU file {path} does not exist")
        try:
            md = read_model_description(str(path))
        except Exception as e:  # noqa: BLE001 - any unreadable archive is the user's file
            raise CosimError(f"{path}: not a readable FMI 2.0 FMU ({e})") from None
        if md.fmiVersion != "2.0" or md.coSimulation is None:
            raise CosimError(f"{path}: cosim runs FMI 2.0 co-simulation FMUs; this is FMI {md.fmiVersion}"
                             f"{'' if md.coSimulation else ' without co-simulation'}")
        variables = {}
        for v in md.modelVariables:
            variables[v.name] = Variable(v.name, v.valueReference, v.type, v.causality, v.variability,
                                         _typed(v.type, v.start), getattr(v, "unit", None), v.description,
                                         min=_number(getattr(v, "min", None)), max=_number(getattr(v, "max", None)))
        inputs = [n for n, v in variables.items() if v.causality == "input"]
        for u in md.outputs:
            deps = u.dependencies
            variables[u.variable.name].depends_on = inputs if deps is None else \
                [d.name for d in deps if d.causality == "input"]
        for v in variables.values():
            if v.causality == "output" and v.depends_on is None:
                v.depends_on = inputs
        with zipfile.ZipFile(path) as z:
            xml = z.read("modelDescription.xml")
        cs = md.coSimulation
        return cls(path, md.guid, md.modelName, cs.modelIdentifier, variables,
                   bool(cs.canGetAndSetFMUstate), bool(cs.canSerializeFMUstate),
                   bool(cs.canHandleVariableCommunicationStepSize), xml)

    def names(self, causality: str) -> list[str]:
        return [n for n, v in self.variables.items() if v.causality == causality]
