"""Build cosim's own FMUs from ``fmus/`` with pythonfmu, into a content-keyed cache.

Each built-in FMU is one script ``fmus/cosim_<name>.py``; the physics kernel
``fmus/cosim_kernel`` is bundled into every FMU.  The cache key hashes the
script, the kernel, this file and the pythonfmu version, so any change of
source rebuilds exactly what it touches.  After pythonfmu has written the FMU,
the build completes modelDescription.xml: units, ModelStructure/Outputs with
each output's direct dependencies on inputs (declared by the slave), and
InitialUnknowns, so the FMU passes ``fmpy validate``.

The build runs in a subprocess so that the FMU scripts are never imported
into the orchestrator's own interpreter (the FMUs import them from their own
resources when they are loaded).
"""
from __future__ import annotations

import hashlib
import importlib.resources
import json
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from cosim.errors import CosimError
from cosim.files import fmu_cache

# name -> script; "contact" is the same point contact as "tyre" (e.g. the vertical rail-wheel contact)
BUILTINS = {"mass": "cosim_mass", "strut": "cosim_strut", "tyre": "cosim_tyre", "contact": "cosim_tyre",
            "mechatronic": "cosim_mechatronic", "rig": "cosim_rig",
            "carbody": "cosim_carbody", "bogie": "cosim_bogie", "wheelset": "cosim_wheelset",
            "rail_contact": "cosim_rail_contact", "suspension": "cosim_suspension",
            "suspension_inerter": "cosim_suspension_inerter", "controller": "cosim_controller"}
BUILD_FORMAT = 2


def sources_dir() -> Path:
    """Folder holding the FMU scripts and the kernel: ``$COSIM_FMU_SOURCES`` or the
    package's copy of the repository's ``fmus/``."""
    env = os.environ.get("COSIM_FMU_SOURCES")
    return Path(env) if env else Path(str(importlib.resources.files("cosim.fmu_sources")))


def cache_dir() -> Path:
    """Where built FMUs are kept: ``$COSIM_FMU_CACHE`` or ``~/.cache/cosim/fmus``."""
    return fmu_cache()


def _kernel_files(src: Path) -> list[Path]:
    return sorted(p for p in (src / "cosim_kernel").rglob("*.py"))


def source_key(name: str) -> str:
    """Hash of everything that goes into the built-in FMU ``name``."""
    import pythonfmu

    src = sources_dir()
    h = hashlib.sha256()
    h.update(f"format{BUILD_FORMAT} pythonfmu{pythonfmu.__version__} py{sys.version_info[:2]}".encode())
    for f in [src / f"{BUILTINS[name]}.py", *_kernel_files(src), Path(__file__)]:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def cached_path(name: str) -> Path:
    return cache_dir() / f"{BUILTINS[name]}-{source_key(name)}.fmu"


def builtin_fmu(name: str, rebuild: bool = False) -> Path:
    """Path of the built-in FMU ``name``, building it first when missing or stale."""
    if name not in BUILTINS:
        raise CosimError(f"unknown built-in FMU {name!r}; built-in FMUs are: {', '.join(BUILTINS)}")
    path = cached_path(name)
    if rebuild or not path.exists():
        build([name])
    return path


def build(names=None) -> dict[str, Path]:
    """Build the named built-in FMUs (default: all) into the cache; return their paths."""
    names = list(names or BUILTINS)
    targets = {n: cached_path(n) for n in names}
    cache_dir().mkdir(parents=True, exist_ok=True)
    job, seen = {}, set()
    for n, p in targets.items():  # aliases share a script: build it once
        if p not in seen:
            seen.add(p)
            job[n] = str(p)
    proc = subprocess.run([sys.executable, "-m", "cosim.fmi.build", json.dumps(job)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise CosimError(f"building FMUs {', '.join(names)} failed: {last}")
    return targets


def _build_one(name: str, dest: Path) -> None:
    """Build one FMU (runs in the build subprocess)."""
    from pythonfmu.builder import FmuBuilder, get_model_class

    src = sources_dir()
    script = src / f"{BUILTINS[name]}.py"
    with tempfile.TemporaryDirectory(prefix="cosim_build_") as tmp:
        out = FmuBuilder.build_FMU(script, dest=Path(tmp), project_files=[src / "cosim_kernel"],
                                   canGetAndSetFMUstate=True, canSerializeFMUstate=True)
        cls = get_model_class(script)
        probe = cls(instance_name="probe", resources=str(src))
        complete_model_description(Path(out), probe.output_dependencies, probe.units, probe.ranges)
        part = dest.with_suffix(f".{os.getpid()}.part")
        shutil.move(str(out), part)
        part.replace(dest)  # atomic: concurrent builders never see half an FMU


def complete_model_description(fmu: Path, dependencies: dict, units: dict, ranges: dict | None = None) -> None:
    """Add units, parameter ranges (min, max), output dependencies and InitialUnknowns to ``fmu``'s
    modelDescription.xml."""
    with zipfile.ZipFile(fmu) as z:
        members = {i.filename: z.read(i.filename) for i in z.infolist()}
    root = ET.fromstring(members["modelDescription.xml"])
    variables = root.find("ModelVariables").findall("ScalarVariable")
    index = {v.get("name"): i + 1 for i, v in enumerate(variables)}
    inputs = [v.get("name") for v in variables if v.get("causality") == "input"]
    outputs = [v.get("name") for v in variables if v.get("causality") == "output"]

    used_units = sorted({u for n, u in units.items() if n in index})
    if used_units:
        ud = ET.Element("UnitDefinitions")
        for u in used_units:
            ET.SubElement(ud, "Unit", name=u)
        root.insert(list(root).index(root.find("CoSimulation")) + 1, ud)
        for v in variables:
            u = units.get(v.get("name"))
            real = v.find("Real")
            if u and real is not None:
                real.set("unit", u)

    for v in variables:
        lo, hi, _ = (ranges or {}).get(v.get("name"), (None, None, False))
        real = v.find("Real")
        if real is not None:
            if lo is not None:
                real.set("min", repr(float(lo)))
            if hi is not None:
                real.set("max", repr(float(hi)))

    old = root.find("ModelStructure")
    if old is not None:
        root.remove(old)
    ms = ET.SubElement(root, "ModelStructure")
    if outputs:
        out_el = ET.SubElement(ms, "Outputs")
        init_el = ET.SubElement(ms, "InitialUnknowns")
        for name in outputs:
            deps = dependencies.get(name)
            if deps is None:
                deps = inputs  # undeclared: conservatively every input
            unknown = [d for d in deps if d not in index]
            if unknown:
                raise ValueError(f"output {name!r} declares unknown dependencies {unknown}")
            attrs = {"index": str(index[name]), "dependencies": " ".join(str(index[d]) for d in deps)}
            if deps:
                attrs["dependenciesKind"] = " ".join("dependent" for _ in deps)
            ET.SubElement(out_el, "Unknown", attrs)
            ET.SubElement(init_el, "Unknown", {"index": str(index[name])})
    ET.indent(root)
    members["modelDescription.xml"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in members.items():
            z.writestr(name, data)


if __name__ == "__main__":  # the build subprocess: python -m cosim.fmi.build '{"name": "dest"}'
    sys.path.insert(0, str(sources_dir()))
    for n, d in json.loads(sys.argv[1]).items():
        _build_one(n, Path(d))
