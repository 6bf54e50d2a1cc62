"""Non-Python FMUs for the tests: tests/c_fmu/elements.c compiled with gcc against the FMI 2.0
headers fmpy ships, packaged by hand (modelDescription.xml + binaries/linux64/<id>.so).

``gain``: y = (enable ? sign : 0)·K·u (direct feedthrough; K tunable; enable Boolean, sign Integer).
``lag``: dx/dt = (u − x)/T (T, x0 fixed, label a fixed String), x exact for u held over a step;
outputs also sign (Integer, discrete) and steps (Integer); it cannot change its step size.
"""
from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

import fmpy

SRC = Path(__file__).parent / "c_fmu" / "elements.c"
HEADERS = Path(fmpy.__file__).parent / "c-code"

_VARS = {
    "gain": """
    <ScalarVariable name="K" valueReference="0" causality="parameter" variability="tunable"><Real start="1.0"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="1" causality="input"><Real start="0.0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="2" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="enable" valueReference="0" causality="input" variability="discrete"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="enabled" valueReference="1" causality="output" variability="discrete"><Boolean/></ScalarVariable>
    <ScalarVariable name="sign" valueReference="0" causality="input" variability="discrete"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="steps" valueReference="1" causality="output" variability="discrete"><Integer/></ScalarVariable>""",
    "lag": """
    <ScalarVariable name="T" valueReference="0" causality="parameter" variability="fixed"><Real start="1.0" unit="s"/></ScalarVariable>
    <ScalarVariable name="x0" valueReference="1" causality="parameter" variability="fixed"><Real start="0.0"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="2" causality="input"><Real start="0.0"/></ScalarVariable>
    <ScalarVariable name="x" valueReference="3" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="sign" valueReference="0" causality="output" variability="discrete"><Integer/></ScalarVariable>
    <ScalarVariable name="steps" valueReference="1" causality="output" variability="discrete"><Integer/></ScalarVariable>
    <ScalarVariable name="label" valueReference="0" causality="parameter" variability="fixed"><String start="lag"/></ScalarVariable>""",
}
# (output index, dependencies) in ModelVariables order (1-based)
_STRUCTURE = {"gain": [(3, "2 4 6"), (5, "4"), (7, "")], "lag": [(4, ""), (5, ""), (6, "")]}
_UNITS = {"gain": "", "lag": '<UnitDefinitions><Unit name="s"><BaseUnit s="1"/></Unit></UnitDefinitions>'}


def _model_description(kind: str, identifier: str, rollback: bool, variable_step: bool) -> str:
    def deps(d):
        return f' dependencies="{d}"' + (' dependenciesKind="' + " ".join("fixed" for _ in d.split()) + '"'
                                         if d else "")

    outs = "".join(f'<Unknown index="{i}"{deps(d)}/>' for i, d in _STRUCTURE[kind])
    flag = lambda b: "true" if b else "false"  # noqa: E731
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{identifier}" guid="{{c0517e{len(identifier):02d}-{kind}-{int(rollback)}{int(variable_step)}}}"
  generationTool="gcc (cosim tests)" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{identifier}" canHandleVariableCommunicationStepSize="{flag(variable_step)}"
    canGetAndSetFMUstate="{flag(rollback)}" canSerializeFMUstate="{flag(rollback)}" canNotUseMemoryManagementFunctions="true"/>
  {_UNITS[kind]}
  <ModelVariables>{_VARS[kind]}
  </ModelVariables>
  <ModelStructure>
    <Outputs>{outs}</Outputs>
    <InitialUnknowns>{outs}</InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def build(kind: str, dest: Path, rollback: bool = True, variable_step: bool | None = None) -> Path:
    """Compile ``kind`` ('gain' or 'lag') and package it as ``dest/<identifier>.fmu``."""
    if variable_step is None:
        variable_step = kind != "lag"
    identifier = f"c_{kind}" + ("" if rollback else "_norollback")
    return compile_fmu(SRC, kind.upper(), identifier, _model_description(kind, identifier, rollback, variable_step),
                       "linux64", dest)


def compile_fmu(src: Path, model: str, identifier: str, xml: str, platform: str, dest: Path) -> Path:
    """gcc ``src`` with -DMODEL_<model> against fmpy's headers into ``dest/<identifier>.fmu``
    (modelDescription.xml, binaries/<platform>/<identifier>.so, the source)."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    so = dest / f"{identifier}.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "-Wall", "-Werror", f"-DMODEL_{model}",
                    f"-I{HEADERS}", str(src), "-o", str(so), "-lm"], check=True, capture_output=True, text=True)
    fmu = dest / f"{identifier}.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", xml)
        z.write(so, f"binaries/{platform}/{identifier}.so")
        z.write(src, f"sources/{src.name}")
    return fmu
