"""SSP 1.0 (System Structure and Parameterization) export and import of orchestrations.

``export`` writes one ``.ssp`` archive (a zip)::

    SystemStructure.ssd        components, connectors, connections, DefaultExperiment
    resources/<fmu>.fmu        every FMU the system uses (one file per FMU, shared by instances)
    resources/parameters.ssv   parameter values, bound at the system as "<instance>.<parameter>"
    resources/tracks/<csv>     the track file, when the orchestration has one

It follows SSP 1.0 as ``fmpy.ssp`` reads it (validated against the XSD fmpy
ships).  What SSP has no words for goes where other tools ignore it:

- **Track and time sources** become *system input connectors*, one per driven
  input (``track.<instance>.<input>``, ``source.<name>``), connected to the
  inputs they drive.  Another tool feeds them as signal generators (fmpy:
  ``simulate_ssp(..., input={"track.tyre.road.z.x": f})``); cosim reads their
  definition (file, speed, offsets, kind, value) from the ``org.cosim.run``
  annotation and drives them as ``cosim run`` does.
- **Run options** (step size, algorithm, extrapolation, log patterns, the
  description) are in the same annotation; start and stop time are the
  DefaultExperiment's.
- **Summed connections** (several outputs into one input) have no SSP
  equivalent and are refused at export, naming the connection.
- **Impedance connections** (an element's K, C, B into a body's inputs of the
  same names) go into the annotation, not the SSD: a master that does not
  couple by impedance must not feed them to the bodies.  cosim restores them.
- The SSV leaves out values equal to the FMU's own start value: the FMU is
  in the archive, so nothing is lost, and a tool that cannot set String
  parameters (fmpy 0.3) runs a system whose String parameters keep their
  defaults.

Only connected inputs and outputs are declared as connectors (every input
connector of a component must be connected, as fmpy requires); parameters
in the SSV are declared as ``parameter`` connectors.

``load`` reads an ``.ssp`` back into an :class:`~cosim.orchestration.Orchestration`
(extracted safely, once per archive content: :mod:`cosim.fmi.extract`), so ``cosim run SYSTEM.ssp``
takes the same options as a JSON run.  Any SSP 1.0 system of FMI 2.0 or 3.0
co-simulation FMUs with one-to-one connections imports; one without the
cosim annotation runs with the default algorithm (auto), extrapolation 1 and the step size
``stop_time / 1000`` unless ``--step-size`` says otherwise.
"""
from __future__ import annotations

import json
import zipfile
from pathlib import Path

from lxml import etree

from cosim import orchestration as _orch
from cosim.coupling.impedance import body_force
from cosim.fmi import build as fmubuild
from cosim.errors import CosimError
from cosim.fmi.extract import extracted

NS = {
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
ANNOTATION = "org.cosim.run"
COSIM_NS = "https://cosim.invalid/ssp/run/1"  # the annotation's element namespace (a name, not a URL to fetch)
PARAMETERS = "resources/parameters.ssv"


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _text(value, vtype: str) -> str:
    if vtype == "Boolean":
        return "true" if value else "false"
    if vtype == "Real":
        return repr(float(value))
    return str(int(value)) if vtype in ("Integer", "Enumeration") else str(value)


def _same(value, start, vtype: str) -> bool:
    if start is None:
        return False
    if vtype == "Real":
        return float(value) == float(start)
    return value == start


# -- export ---------------------------------------------------------------------------------------
def export(orchestration, output, sets=(), stop_time=None, step_size=None, algorithm=None,
           extrapolation=None, sources=()) -> Path:
    """Write the orchestration (a path or a loaded one) as an SSP 1.0 archive; returns its path."""
    orch = orchestration if isinstance(orchestration, _orch.Orchestration) else _orch.load(
        orchestration, sets=sets, stop_time=stop_time, step_size=step_size, algorithm=algorithm,
        extrapolation=extrapolation, sources=sources)
    for c in orch.connections:
        if len(c.sources) > 1:
            raise CosimError(f"{orch.path}: {c.where}: sums {', '.join(c.sources)} into {c.target}; SSP 1.0 "
                             f"has no sum connection, so this system cannot be exported (give the input "
                             f"one output, e.g. one port per element on the body)")
    output = Path(output)
    name = orch.path.stem

    # FMU files in the archive: one per FMU file, named after the built-in or the file
    fmu_names: dict[Path, str] = {}
    for inst, info in orch.fmus.items():
        if info.path not in fmu_names:
            ref = orch.instances[inst]["fmu"]
            stem = ref if ref in fmubuild.BUILTINS else Path(ref).stem
            taken = set(fmu_names.values())
            cand, k = f"resources/{stem}.fmu", 2
            while cand in taken:
                cand, k = f"resources/{stem}_{k}.fmu", k + 1
            fmu_names[info.path] = cand

    impedance = [c for c in orch.connections if body_force(orch, c.target)]
    plain = [c for c in orch.connections if not body_force(orch, c.target)]
    # connectors in use
    used: dict[str, dict[str, str]] = {i: {} for i in orch.instances}  # instance -> variable -> kind
    for c in plain:
        i, v = c.target.split(".", 1)
        used[i][v] = "input"
        j, w = c.sources[0].split(".", 1)
        used[j][w] = "output"
    externals = []  # (system connector, target)
    for t in orch.track_inputs:
        externals.append((f"track.{t.target}", t.target))
    for s in orch.source_inputs:
        externals.append((f"source.{s.name}", s.target))
    for _, target in externals:
        i, v = target.split(".", 1)
        used[i][v] = "input"
    params: list[tuple[str, str, object]] = []  # (instance.parameter, type, value)
    for inst in orch.instances:
        info = orch.fmus[inst]
        for pname, value in orch.scalar_parameters(inst).items():
            var = info.variables[pname]
            if _same(value, var.start, var.type):
                continue
            if var.type == "Integer" and not -2 ** 31 <= value < 2 ** 31:
                raise CosimError(f"{orch.path}: instances.{inst}.parameters.{pname}: {value} does not fit SSP 1.0's "
                                 f"32-bit Integer; this system cannot be exported with it")
            params.append((f"{inst}.{pname}", var.type, value))
            if var.causality == "parameter":
                used[inst].setdefault(pname, "parameter")

    root = etree.Element(_q("ssd", "SystemStructureDescription"), nsmap={k: v for k, v in NS.items()},
                         version="1.0", name=name, generationTool="cosim")
    system = etree.SubElement(root, _q("ssd", "System"), name=name)
    if orch.description:
        system.set("description", orch.description)
    if externals:
        conns = etree.SubElement(system, _q("ssd", "Connectors"))
        for cname, _ in externals:
            c = etree.SubElement(conns, _q("ssd", "Connector"), name=cname, kind="input")
            etree.SubElement(c, _q("ssc", "Real"))
    if params:
        pbs = etree.SubElement(system, _q("ssd", "ParameterBindings"))
        etree.SubElement(pbs, _q("ssd", "ParameterBinding"), source=PARAMETERS)
    elements = etree.SubElement(system, _q("ssd", "Elements"))
    for inst in orch.instances:
        info = orch.fmus[inst]
        comp = etree.SubElement(elements, _q("ssd", "Component"), name=inst,
                                type="application/x-fmu-sharedlibrary", source=fmu_names[info.path])
        if used[inst]:
            conns = etree.SubElement(comp, _q("ssd", "Connectors"))
            for v in info.variables:  # modelDescription order
                if v in used[inst]:
                    c = etree.SubElement(conns, _q("ssd", "Connector"), name=v, kind=used[inst][v])
                    vt = info.variables[v].type
                    etree.SubElement(c, _q("ssc", "Integer" if vt == "Enumeration" else vt))
    if plain or externals:
        cons = etree.SubElement(system, _q("ssd", "Connections"))
        for c in plain:
            j, w = c.sources[0].split(".", 1)
            i, v = c.target.split(".", 1)
            etree.SubElement(cons, _q("ssd", "Connection"), startElement=j, startConnector=w,
                             endElement=i, endConnector=v)
        for cname, target in externals:
            i, v = target.split(".", 1)
            etree.SubElement(cons, _q("ssd", "Connection"), startConnector=cname, endElement=i, endConnector=v)
    etree.SubElement(root, _q("ssd", "DefaultExperiment"), startTime=repr(orch.start_time),
                     stopTime=repr(orch.stop_time))

    raw = orch.raw
    run = {"step_size": orch.step_size, "algorithm": raw.get("algorithm"), "description": orch.description}
    if impedance:
        run["impedance_connections"] = [[c.sources[0], c.target] for c in impedance]
    for key in ("log", "sources"):
        if key in raw:
            run[key] = raw[key]
    files = {}
    if orch.track:
        tpath = _orch.track_file(orch)
        member = f"resources/tracks/{tpath.name}"
        files[member] = tpath.read_bytes() if tpath.exists() else None
        if files[member] is None:
            raise CosimError(f"{orch.path}: track.file: {tpath} does not exist")
        run["track"] = dict(raw["track"], file=member)
    anns = etree.SubElement(root, _q("ssd", "Annotations"))
    ann = etree.SubElement(anns, _q("ssc", "Annotation"), type=ANNOTATION)
    etree.SubElement(ann, f"{{{COSIM_NS}}}Run", nsmap={"cosim": COSIM_NS}).text = json.dumps(run, indent=1)

    output.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(output, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", etree.tostring(root, pretty_print=True, xml_declaration=True,
                                                         encoding="UTF-8"))
        for path, member in fmu_names.items():
            z.write(path, member)
        if params:
            z.writestr(PARAMETERS, _ssv(name, params))
        for member, data in files.items():
            z.writestr(member, data)
    return output


def _ssv(name: str, params) -> bytes:
    root = etree.Element(_q("ssv", "ParameterSet"), nsmap={"ssv": NS["ssv"], "ssc": NS["ssc"]},
                         version="1.0", name=name)
    ps = etree.SubElement(root, _q("ssv", "Parameters"))
    for full, vtype, value in params:
        p = etree.SubElement(ps, _q("ssv", "Parameter"), name=full)
        etree.SubElement(p, _q("ssv", "Integer" if vtype == "Enumeration" else vtype), value=_text(value, vtype))
    return etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")


# -- import ---------------------------------------------------------------------------------------
def _parse(z: zipfile.ZipFile, member: str, where: str):
    try:
        return etree.fromstring(z.read(member))
    except KeyError:
        raise CosimError(f"{where}: the archive has no {member}") from None
    except etree.XMLSyntaxError as e:
        raise CosimError(f"{where}: {member}: malformed XML: {e}") from None


def _value(p, where: str):
    for vtype, conv in (("Real", float), ("Integer", int), ("Enumeration", str), ("String", str),
                        ("Boolean", lambda s: s.strip().lower() in ("true", "1"))):
        e = p.find(f"ssv:{vtype}", NS)
        if e is not None:
            try:
                return conv(e.get("value"))
            except (TypeError, ValueError):
                raise CosimError(f"{where}: parameter {p.get('name')!r}: expected a {vtype} value, "
                                 f"got {e.get('value')!r}") from None
    raise CosimError(f"{where}: parameter {p.get('name')!r}: no Real, Integer, Boolean or String value")


def to_raw(path) -> tuple[dict, Path]:
    """The orchestration dict of an SSP archive and the folder it was extracted to."""
    path = Path(path)
    if not path.exists():
        raise CosimError(f"SSP file {path} does not exist")
    if not zipfile.is_zipfile(path):
        raise CosimError(f"{path}: not an SSP archive (expected a zip with SystemStructure.ssd)")
    with zipfile.ZipFile(path) as z:
        root = _parse(z, "SystemStructure.ssd", str(path))
        ssd = f"{path}: SystemStructure.ssd"
        system = root.find("ssd:System", NS)
        if root.tag != _q("ssd", "SystemStructureDescription") or system is None:
            raise CosimError(f"{ssd}: expected an SSP 1.0 SystemStructureDescription with a System")
        if system.find("ssd:Elements/ssd:System", NS) is not None:
            raise CosimError(f"{ssd}: System {system.get('name')!r}: nested systems are not supported")
        dest = extracted(path)

        instances = {}
        for c in system.findall("ssd:Elements/ssd:Component", NS):
            cname = c.get("name")
            ctype = c.get("type", "application/x-fmu-sharedlibrary")
            if ctype != "application/x-fmu-sharedlibrary":
                raise CosimError(f"{ssd}: Component {cname!r}: type {ctype!r}; expected an FMU "
                                 f"(application/x-fmu-sharedlibrary)")
            src = c.get("source", "")
            if "://" in src or not (dest / src).is_file():
                raise CosimError(f"{ssd}: Component {cname!r}: source {src!r} is not a file in the archive")
            instances[cname] = {"fmu": str(dest / src), "parameters": {}}

        def bind(binding, where, component=None):
            src = binding.get("source")
            if src is not None:
                pset = _parse(z, src, f"{ssd}: {where}")
                prefix = ""
            else:
                pset = binding.find("ssd:ParameterValues/ssv:ParameterSet", NS)
                prefix = binding.get("prefix", "")
                if pset is None:
                    return
            for p in pset.findall("ssv:Parameters/ssv:Parameter", NS):
                full = prefix + p.get("name", "")
                inst, var = (component, full) if component else full.partition(".")[::2]
                if inst not in instances or not var:
                    raise CosimError(f"{ssd}: {where}: parameter {full!r} names no component; components "
                                     f"are {', '.join(instances)}")
                instances[inst]["parameters"][var] = _value(p, f"{ssd}: {where}")

        for b in system.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            bind(b, f"System {system.get('name')!r}")
        for c in system.findall("ssd:Elements/ssd:Component", NS):
            for b in c.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
                bind(b, f"Component {c.get('name')!r}", component=c.get("name"))

        run_el = root.find(f"ssd:Annotations/ssc:Annotation[@type='{ANNOTATION}']/{{{COSIM_NS}}}Run", NS)
        try:
            run = json.loads(run_el.text) if run_el is not None else {}
        except json.JSONDecodeError as e:
            raise CosimError(f"{ssd}: annotation {ANNOTATION}: malformed JSON: {e.msg}") from None
        system_inputs = {c.get("name") for c in system.findall("ssd:Connectors/ssd:Connector", NS)}
        connections = []
        for k, c in enumerate(system.findall("ssd:Connections/ssd:Connection", NS)):
            a, b = c.get("startElement"), c.get("endElement")
            if a is None:  # from a system input: a track or time source the annotation defines
                if c.get("startConnector") not in system_inputs:
                    raise CosimError(f"{ssd}: Connection {k + 1}: startConnector {c.get('startConnector')!r} "
                                     f"is not a connector of the system")
                if "track" not in run and "sources" not in run:
                    raise CosimError(f"{ssd}: Connection {k + 1}: system input {c.get('startConnector')!r} "
                                     f"drives {b}.{c.get('endConnector')}, but no {ANNOTATION} annotation "
                                     f"says what it is; connect the input inside the system instead")
                continue
            if b is None:
                continue  # to a system output: nothing to drive
            for e in (a, b):
                if e not in instances:
                    raise CosimError(f"{ssd}: Connection {k + 1}: no component {e!r}; components are "
                                     f"{', '.join(instances)}")
            if c.find("ssc:LinearTransformation", NS) is not None or \
                    c.find("ssd:LinearTransformation", NS) is not None:
                raise CosimError(f"{ssd}: Connection {k + 1}: transformations are not supported")
            connections.append({"from": f"{a}.{c.get('startConnector')}", "to": f"{b}.{c.get('endConnector')}"})

    exp = root.find("ssd:DefaultExperiment", NS)
    start = float(exp.get("startTime", 0.0)) if exp is not None else 0.0
    stop = float(exp.get("stopTime", 1.0)) if exp is not None and exp.get("stopTime") else None
    if stop is None:
        raise CosimError(f"{ssd}: DefaultExperiment: expected a stopTime")
    connections += [{"from": a, "to": b} for a, b in run.get("impedance_connections", [])]
    raw = {"description": run.get("description") or system.get("description", ""), "instances": instances,
           "connections": connections, "start_time": start, "stop_time": stop,
           "step_size": run.get("step_size", (stop - start) / 1000.0)}
    if run.get("algorithm"):
        raw["algorithm"] = run["algorithm"]
    for key in ("log", "sources"):
        if key in run:
            raw[key] = run[key]
    if "track" in run:
        raw["track"] = dict(run["track"], file=str(dest / run["track"]["file"]))
    return raw, dest


def load(path, **overrides) -> _orch.Orchestration:
    """An SSP archive as a validated :class:`Orchestration` (same overrides as ``orchestration.load``)."""
    raw, _ = to_raw(path)
    return _orch.load(path, raw=raw, **overrides)
