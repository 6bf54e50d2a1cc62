"""FMI 3.0 co-simulation FMUs for the tests: tests/c_fmu/elements3.c compiled with gcc against the
FMI 3.0 headers fmpy ships, packaged by hand (modelDescription.xml + binaries/x86_64-linux/<id>.so).

``tyre``: cosim's tyre point contact (k, c, liftoff, F_static; ports top.z and road.z, impedance
top.z.K/C) — the same equations as fmus/cosim_tyre.py, written separately in C.
``lag``: dx/dt = (u − x)/T (a continuous state); ``lag_nostate`` the same without state save.
``ball``: a bouncing ball, a state event (ground) and a time event (t_kick) inside doStep.
``types``: Float32, Int8, UInt8, UInt16, Int32, Int64, Boolean, String and array variables:
y[2] = gain·A[2,3]·u[3], s = flag ? n : −n, count (doStep count), big = 10¹²·n, label_length.
"""
from __future__ import annotations

from pathlib import Path

from c_fmus import compile_fmu

SRC = Path(__file__).parent / "c_fmu" / "elements3.c"

_TIME = '<Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"/>'
_VARS = {
    "tyre": """
    <Float64 name="k" valueReference="1" causality="parameter" variability="tunable" start="192000.0" unit="N/m"/>
    <Float64 name="c" valueReference="2" causality="parameter" variability="tunable" start="0.0"/>
    <Boolean name="liftoff" valueReference="3" causality="parameter" variability="tunable" start="false"/>
    <Float64 name="F_static" valueReference="4" causality="parameter" variability="tunable" start="3560.0" unit="N"/>
    <Float64 name="top.z.x" valueReference="5" causality="input" start="0.0" unit="m"/>
    <Float64 name="top.z.v" valueReference="6" causality="input" start="0.0" unit="m/s"/>
    <Float64 name="road.z.x" valueReference="7" causality="input" start="0.0" unit="m"/>
    <Float64 name="road.z.v" valueReference="8" causality="input" start="0.0" unit="m/s"/>
    <Float64 name="top.z.F" valueReference="9" causality="output" unit="N"/>
    <Float64 name="road.z.F" valueReference="10" causality="output" unit="N"/>
    <Float64 name="load" valueReference="11" causality="output" unit="N"/>
    <Float64 name="deflection" valueReference="12" causality="output" unit="m"/>
    <Float64 name="contact" valueReference="13" causality="output"/>
    <Float64 name="top.z.K" valueReference="14" causality="output" unit="N/m"/>
    <Float64 name="top.z.C" valueReference="15" causality="output"/>""",
    "lag": """
    <Float64 name="T" valueReference="1" causality="parameter" variability="fixed" start="1.0" unit="s"/>
    <Float64 name="x0" valueReference="2" causality="parameter" variability="fixed" start="0.0"/>
    <Float64 name="u" valueReference="3" causality="input" start="0.0"/>
    <Float64 name="x" valueReference="4" causality="output"/>""",
    "ball": """
    <Float64 name="g" valueReference="1" causality="parameter" variability="fixed" start="9.81" unit="m/s2"/>
    <Float64 name="e" valueReference="2" causality="parameter" variability="fixed" start="0.7"/>
    <Float64 name="h0" valueReference="3" causality="parameter" variability="fixed" start="1.0" unit="m"/>
    <Float64 name="t_kick" valueReference="4" causality="parameter" variability="fixed" start="1e9" unit="s"/>
    <Float64 name="v_kick" valueReference="5" causality="parameter" variability="fixed" start="0.0" unit="m/s"/>
    <Float64 name="h" valueReference="6" causality="output" unit="m"/>
    <Float64 name="v" valueReference="7" causality="output" unit="m/s"/>
    <Int32 name="bounces" valueReference="8" causality="output" variability="discrete"/>""",
    "types": """
    <Float64 name="u" valueReference="1" causality="input" start="0 0 0"><Dimension start="3"/></Float64>
    <Float64 name="A" valueReference="2" causality="parameter" variability="tunable" start="1 2 3 4 5 6"><Dimension start="2"/><Dimension start="3"/></Float64>
    <Float64 name="y" valueReference="3" causality="output"><Dimension start="2"/></Float64>
    <Float32 name="gain" valueReference="4" causality="parameter" variability="tunable" start="1.0"/>
    <Int8 name="n" valueReference="5" causality="input" variability="discrete" start="0"/>
    <Int32 name="s" valueReference="6" causality="output" variability="discrete"/>
    <UInt16 name="count" valueReference="7" causality="output" variability="discrete"/>
    <Int64 name="big" valueReference="8" causality="output" variability="discrete"/>
    <UInt8 name="label_length" valueReference="9" causality="output" variability="discrete"/>
    <Boolean name="flag" valueReference="10" causality="input" variability="discrete" start="false"/>
    <String name="label" valueReference="11" causality="parameter" variability="fixed"><Start value="types"/></String>""",
}
# (output value reference, the value references it depends on)
_STRUCTURE = {"tyre": [(vr, "5 6 7 8") for vr in range(9, 16) if vr != 12] + [(12, "5 7")],
              "lag": [(4, "")], "ball": [(6, ""), (7, ""), (8, "")],
              "types": [(3, "1"), (6, "5 10"), (7, ""), (8, "5"), (9, "")]}
_UNITS = ('<UnitDefinitions><Unit name="s"><BaseUnit s="1"/></Unit><Unit name="m"><BaseUnit m="1"/></Unit>'
          '<Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit><Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>'
          '<Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit><Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>'
          '</UnitDefinitions>')
MODEL = {"tyre": "TYRE", "lag": "LAG", "lag_nostate": "LAG", "ball": "BALL", "types": "TYPES"}


def _model_description(kind: str, identifier: str, state: bool) -> str:
    def deps(d):
        return f' dependencies="{d}" dependenciesKind="' + " ".join("dependent" for _ in d.split()) + '"' if d else \
            ' dependencies=""'

    outs = "".join(f'<Output valueReference="{vr}"{deps(d)}/>' for vr, d in _STRUCTURE[kind])
    initial = "".join(f'<InitialUnknown valueReference="{vr}"/>' for vr, _ in _STRUCTURE[kind])
    flag = "true" if state else "false"
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="{identifier}" instantiationToken="{{c0517e3{len(identifier):02d}-{kind}-{int(state)}}}"
  generationTool="gcc (cosim tests)" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="{identifier}" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="{flag}" canSerializeFMUState="{flag}" hasEventMode="false"/>
  {_UNITS}
  <ModelVariables>
    {_TIME}{_VARS[kind]}
  </ModelVariables>
  <ModelStructure>{outs}{initial}</ModelStructure>
</fmiModelDescription>
"""


def build(name: str, dest: Path) -> Path:
    """Compile ``name`` (a key of MODEL) and package it as ``dest/c3_<name>.fmu``."""
    kind = name.removesuffix("_nostate")
    identifier = f"c3_{name}"
    return compile_fmu(SRC, MODEL[name], identifier, _model_description(kind, identifier, name == kind),
                       "x86_64-linux", dest)
