"""An SSP 1.0 archive read as an orchestration (see :mod:`cosim.ssp`)."""
from __future__ import annotations

import math
import zipfile
import zlib
from pathlib import Path

from lxml import etree

from cosim import orchestration as _orch
from cosim.errors import CosimError, clip, shown
from cosim.files import parse_json
from cosim.schema import unknown_keys
from cosim.fmi.extract import extracted
from cosim.ssp.format import ANNOTATION, COSIM_NS, NS, qname


MAX_XML = 64 * 2**20  # [bytes] an SSD or SSV, uncompressed
_PARSER = etree.XMLParser(resolve_entities=False, no_network=True)  # no entity expansion, no fetching


MAX_PARAMETERS = 1_000_000  # parameter values an archive's bindings set, all together
RUN_KEYS = {"step_size", "step", "algorithm", "description", "impedance_connections", "log", "sources", "track"}

def _parse(z: zipfile.ZipFile, member: str, where: str):
    try:
        size = z.getinfo(member).file_size
    except KeyError:
        raise CosimError(f"{where}: the archive has no {member}") from None
    if size > MAX_XML:
        raise CosimError(f"{where}: {member} is {size / 2**20:.0f} MiB uncompressed; at most "
                         f"{MAX_XML // 2**20} MiB is read")
    try:
        return etree.fromstring(z.read(member), _PARSER)
    except (zipfile.BadZipFile, zlib.error, EOFError) as e:
        raise CosimError(f"{where}: {member}: cannot be read from the archive ({e})") from None
    except etree.XMLSyntaxError as e:
        if "memory" in str(e).lower():
            raise MemoryError from None  # libxml2 out of memory, not the file's fault
        raise CosimError(f"{where}: {member}: malformed XML: {e}") from None


def _boolean(text: str) -> bool:
    word = text.strip().lower()
    if word not in ("true", "false", "1", "0"):
        raise ValueError(word)
    return word in ("true", "1")


def _value(p, where: str):
    for vtype, conv in (("Real", float), ("Integer", int), ("Enumeration", str), ("String", str),
                        ("Boolean", _boolean)):
        e = p.find(f"ssv:{vtype}", NS)
        if e is not None:
            try:
                if e.get("value") is None:
                    raise ValueError
                return conv(e.get("value"))
            except (TypeError, ValueError, AttributeError):
                raise CosimError(f"{where}: parameter {shown(p.get('name'))}: expected a {vtype} value, "
                                 f"got {shown(e.get('value'))}") from None
    raise CosimError(f"{where}: parameter {shown(p.get('name'))}: no Real, Integer, Boolean or String value")


def _inside(dest: Path, member, where: str, what: str) -> Path:
    """The file ``member`` names inside the extracted archive ``dest``; one line when it is absolute,
    reaches outside the archive (``..``, a symlink) or is not a file there."""
    if not isinstance(member, str) or not member or "://" in member or Path(member).is_absolute():
        raise CosimError(f"{where}: {what} {str(member)[:80]!r} is not a file in the archive")
    target = (dest / member).resolve()
    if not target.is_relative_to(dest.resolve()) or not target.is_file():
        raise CosimError(f"{where}: {what} {member[:80]!r} is not a file in the archive (everything an SSP "
                         f"names must be inside it)")
    return target


def _time(exp, name: str, default, where: str):
    """A DefaultExperiment time attribute [s] as a finite number (``default`` when absent)."""
    text = exp.get(name) if exp is not None else None
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not math.isfinite(value):
        raise CosimError(f"{where}: DefaultExperiment {name}: expected a finite number of seconds, got "
                         f"{text[:40]!r}")
    return value


def to_raw(path) -> tuple[dict, Path]:
    """The orchestration dict of an SSP archive and the folder it was extracted to."""
    path = Path(path)
    if not path.exists():
        raise CosimError(f"SSP file {path} does not exist")
    if not path.is_file():
        raise CosimError(f"{path}: not a regular file; expected an SSP archive")
    if not zipfile.is_zipfile(path):
        raise CosimError(f"{path}: not an SSP archive (expected a zip with SystemStructure.ssd)")
    with zipfile.ZipFile(path) as z:
        root = _parse(z, "SystemStructure.ssd", str(path))
        ssd = f"{path}: SystemStructure.ssd"
        system = root.find("ssd:System", NS)
        if root.tag != qname("ssd", "SystemStructureDescription") or system is None:
            raise CosimError(f"{ssd}: expected an SSP 1.0 SystemStructureDescription with a System")
        if system.find("ssd:Elements/ssd:System", NS) is not None:
            raise CosimError(f"{ssd}: System {system.get('name')!r}: nested systems are not supported")
        dest = extracted(path)

        instances = {}
        for c in system.findall("ssd:Elements/ssd:Component", NS):
            cname = c.get("name")
            if not cname or cname in instances:
                raise CosimError(f"{ssd}: Component {shown(cname)}: " + ("a second component of this name; give each "
                                 "its own" if cname else "expected a name"))
            ctype = c.get("type", "application/x-fmu-sharedlibrary")
            if ctype != "application/x-fmu-sharedlibrary":
                raise CosimError(f"{ssd}: Component {cname!r}: type {ctype!r}; expected an FMU "
                                 f"(application/x-fmu-sharedlibrary)")
            src = _inside(dest, c.get("source", ""), f"{ssd}: Component {cname!r}", "source")
            instances[cname] = {"fmu": str(src), "parameters": {}}

        parsed, applied, read_bytes = {}, [0], [0]  # each .ssv parsed once; parameters set; its XML so far

        def bind(binding, where, component=None):
            src = binding.get("source")
            at = f"{ssd}: {where}"
            if src is not None:
                if src not in parsed:
                    try:
                        read_bytes[0] += z.getinfo(src).file_size
                    except KeyError:
                        pass  # _parse names the missing member
                    if read_bytes[0] > MAX_XML:
                        raise CosimError(f"{at}: the archive's .ssv files come to more than {MAX_XML // 2**20} MiB "
                                         f"of XML, the most cosim reads from one archive")
                    parsed[src] = _parse(z, src, at)
                pset = parsed[src]
                prefix, at = "", f"{path}: {clip(src, 60)} (bound in {where})"
            else:
                pset = binding.find("ssd:ParameterValues/ssv:ParameterSet", NS)
                prefix = binding.get("prefix", "")
                if pset is None:
                    return
            for p in pset.findall("ssv:Parameters/ssv:Parameter", NS):
                applied[0] += 1
                if applied[0] > MAX_PARAMETERS:
                    raise CosimError(f"{at}: the archive's bindings set more than {MAX_PARAMETERS} parameters")
                full = prefix + p.get("name", "")
                inst, var = (component, full) if component else full.partition(".")[::2]
                if inst not in instances or not var:
                    raise CosimError(f"{at}: parameter {shown(full)} names no component; components "
                                     f"are {', '.join(instances)}")
                value = _value(p, at)
                if var == "file" and isinstance(value, str) and value:  # a file an FMU reads: inside the archive
                    value = str(_inside(dest, value, f"{at}: parameter {shown(full)}", "file"))
                instances[inst]["parameters"][var] = value

        for b in system.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
            bind(b, f"System {system.get('name')!r}")
        for c in system.findall("ssd:Elements/ssd:Component", NS):
            for b in c.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
                bind(b, f"Component {c.get('name')!r}", component=c.get("name"))

        run_el = root.find(f"ssd:Annotations/ssc:Annotation[@type='{ANNOTATION}']/{{{COSIM_NS}}}Run", NS)
        run = parse_json(run_el.text or "", f"{ssd}: annotation {ANNOTATION}") if run_el is not None else {}
        if not isinstance(run, dict):
            raise CosimError(f"{ssd}: annotation {ANNOTATION}: expected a JSON object")
        if set(run) - RUN_KEYS:
            raise CosimError(unknown_keys(f"{ssd}: annotation {ANNOTATION}", set(run) - RUN_KEYS, RUN_KEYS))
        pairs = run.get("impedance_connections", [])
        if not (isinstance(pairs, list) and all(isinstance(q, list) and len(q) == 2 and
                                                all(isinstance(x, str) for x in q) for q in pairs)):
            raise CosimError(f"{ssd}: annotation {ANNOTATION}: impedance_connections: expected a list of "
                             f"[\"from\", \"to\"] pairs")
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
    start = _time(exp, "startTime", 0.0, ssd)
    stop = _time(exp, "stopTime", None, ssd)
    if stop is None:
        raise CosimError(f"{ssd}: DefaultExperiment: expected a stopTime")
    connections += [{"from": a, "to": b} for a, b in run.get("impedance_connections", [])]
    raw = {"description": run.get("description") or system.get("description", ""), "instances": instances,
           "connections": connections, "start_time": start, "stop_time": stop,
           "step_size": run.get("step_size", (stop - start) / 1000.0)}
    if run.get("algorithm"):
        raw["algorithm"] = run["algorithm"]
    for key in ("log", "sources", "step"):
        if key in run:
            raw[key] = run[key]
    if "track" in run:
        if not isinstance(run["track"], dict) or "file" not in run["track"]:
            raise CosimError(f"{ssd}: annotation {ANNOTATION}: track: expected an object with a \"file\"")
        raw["track"] = dict(run["track"], file=str(_inside(dest, run["track"]["file"], f"{ssd}: annotation "
                                                                                       f"{ANNOTATION}: track",
                                                           "file")))
    return raw, dest


def load(path, **overrides) -> _orch.Orchestration:
    """An SSP archive as a validated :class:`Orchestration` (same overrides as ``orchestration.load``)."""
    raw, _ = to_raw(path)
    return _orch.load(path, raw=raw, **overrides)
