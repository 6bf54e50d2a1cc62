"""An orchestration written as an SSP 1.0 archive (see :mod:`cosim.ssp`)."""
from __future__ import annotations

import json
import zipfile
from pathlib import Path

from lxml import etree

from cosim import orchestration as _orch
from cosim.coupling.impedance import body_force
from cosim.errors import CosimError
from cosim.files import check_target, writing
from cosim.fmi import build as fmubuild
from cosim.ssp.format import ANNOTATION, COSIM_NS, NS, PARAMETERS, is_start_value, qname, value_text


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
    inputs = [(orch.path, "the orchestration being exported")]
    inputs += [(info.path, f"the FMU of {inst}") for inst, info in orch.fmus.items()]
    inputs += [(Path(s["parameters"]["file"]), f"the data file of {inst}") for inst, s in orch.instances.items()
               if isinstance(s.get("parameters", {}).get("file"), str) and s["parameters"]["file"]]
    output = check_target(output, inputs, "SSP archive")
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
    data_files = {}  # member -> file an FMU parameter names (the rig's profile): carried inside the archive
    for inst in orch.instances:
        info = orch.fmus[inst]
        for pname, value in orch.scalar_parameters(inst).items():
            var = info.variables[pname]
            if is_start_value(value, var.start, var.type):
                continue
            if var.type == "Integer" and not -2 ** 31 <= value < 2 ** 31:
                raise CosimError(f"{orch.path}: instances.{inst}.parameters.{pname}: {value} does not fit SSP 1.0's "
                                 f"32-bit Integer; this system cannot be exported with it")
            if pname == "file" and var.type == "String" and value:
                member = f"resources/data/{inst}_{Path(value).name}"
                data_files[member] = Path(value)
                value = member
            params.append((f"{inst}.{pname}", var.type, value))
            if var.causality == "parameter":
                used[inst].setdefault(pname, "parameter")

    root = etree.Element(qname("ssd", "SystemStructureDescription"), nsmap={k: v for k, v in NS.items()},
                         version="1.0", name=name, generationTool="cosim")
    system = etree.SubElement(root, qname("ssd", "System"), name=name)
    if orch.description:
        system.set("description", orch.description)
    if externals:
        conns = etree.SubElement(system, qname("ssd", "Connectors"))
        for cname, _ in externals:
            c = etree.SubElement(conns, qname("ssd", "Connector"), name=cname, kind="input")
            etree.SubElement(c, qname("ssc", "Real"))
    if params:
        pbs = etree.SubElement(system, qname("ssd", "ParameterBindings"))
        etree.SubElement(pbs, qname("ssd", "ParameterBinding"), source=PARAMETERS)
    elements = etree.SubElement(system, qname("ssd", "Elements"))
    for inst in orch.instances:
        info = orch.fmus[inst]
        comp = etree.SubElement(elements, qname("ssd", "Component"), name=inst,
                                type="application/x-fmu-sharedlibrary", source=fmu_names[info.path])
        if used[inst]:
            conns = etree.SubElement(comp, qname("ssd", "Connectors"))
            for v in info.variables:  # modelDescription order
                if v in used[inst]:
                    c = etree.SubElement(conns, qname("ssd", "Connector"), name=v, kind=used[inst][v])
                    vt = info.variables[v].type
                    etree.SubElement(c, qname("ssc", "Integer" if vt == "Enumeration" else vt))
    if plain or externals:
        cons = etree.SubElement(system, qname("ssd", "Connections"))
        for c in plain:
            j, w = c.sources[0].split(".", 1)
            i, v = c.target.split(".", 1)
            etree.SubElement(cons, qname("ssd", "Connection"), startElement=j, startConnector=w,
                             endElement=i, endConnector=v)
        for cname, target in externals:
            i, v = target.split(".", 1)
            etree.SubElement(cons, qname("ssd", "Connection"), startConnector=cname, endElement=i, endConnector=v)
    etree.SubElement(root, qname("ssd", "DefaultExperiment"), startTime=repr(orch.start_time),
                     stopTime=repr(orch.stop_time))

    raw = orch.raw
    run = {"step_size": orch.step_size, "algorithm": raw.get("algorithm"), "description": orch.description}
    if impedance:
        run["impedance_connections"] = [[c.sources[0], c.target] for c in impedance]
    for key in ("log", "sources", "step"):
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
    anns = etree.SubElement(root, qname("ssd", "Annotations"))
    ann = etree.SubElement(anns, qname("ssc", "Annotation"), type=ANNOTATION)
    etree.SubElement(ann, f"{{{COSIM_NS}}}Run", nsmap={"cosim": COSIM_NS}).text = json.dumps(run, indent=1)

    if orch.track:
        inputs.append((_orch.track_file(orch), "the track file"))
    with writing(output, inputs, "SSP archive") as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", etree.tostring(root, pretty_print=True, xml_declaration=True,
                                                         encoding="UTF-8"))
        for path, member in fmu_names.items():
            z.write(path, member)
        if params:
            z.writestr(PARAMETERS, _ssv(name, params))
        for member, data in files.items():
            z.writestr(member, data)
        for member, path in data_files.items():
            z.write(path, member)
    return output


def _ssv(name: str, params) -> bytes:
    root = etree.Element(qname("ssv", "ParameterSet"), nsmap={"ssv": NS["ssv"], "ssc": NS["ssc"]},
                         version="1.0", name=name)
    ps = etree.SubElement(root, qname("ssv", "Parameters"))
    for full, vtype, value in params:
        p = etree.SubElement(ps, qname("ssv", "Parameter"), name=full)
        etree.SubElement(p, qname("ssv", "Integer" if vtype == "Enumeration" else vtype), value=value_text(value, vtype))
    return etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")
