"""``cosim layout ORCH|LOG -o layout.json``: a Foxglove layout made from an orchestration's instances.

Per body its motion (displacement and acceleration plots), per element its force and deflection,
per controller its demand; for rail vehicles the lateral displacement of every wheelset, the floor
accelerations and ΣY of every contact in one plot each.  Paths are the log's own message paths
(:func:`cosim.logs.writer.message_paths`), so every one exists in the log of the same
orchestration.  The layout uses Foxglove's current keys (``foxglovePanelTitle``).
"""
from __future__ import annotations

import json
import string
from dataclasses import dataclass, field
from pathlib import Path

from cosim.errors import CosimError
from cosim.patterns import matches

UNITS = {"x": "m", "v": "m/s", "a": "m/s²", "F": "N", "load": "N", "force": "N", "deflection": "m", "U": "N"}


@dataclass
class PlotSpec:
    title: str
    signals: list[str] = field(default_factory=list)


def _match(names: list[str], *patterns: str) -> list[str]:
    return [n for n in names if any(matches(n, p) for p in patterns)]


def _instance_plots(inst: str, kind: str, names: list[str]) -> list[PlotSpec]:
    """The plots one instance contributes, by what its FMU is."""
    own = [n for n in names if n.startswith(inst + ".")]
    if kind == "mass":
        return [PlotSpec(f"{inst}: displacement [m]", _match(own, f"{inst}.top.z.x")),
                PlotSpec(f"{inst}: acceleration [m/s²]", _match(own, f"{inst}.top.z.a"))]
    if kind in ("strut", "mechatronic"):
        return [PlotSpec(f"{inst}: force [N]", _match(own, f"{inst}.force", f"{inst}.actuator_force")),
                PlotSpec(f"{inst}: deflection [m]", _match(own, f"{inst}.deflection"))]
    if kind in ("tyre", "contact"):
        return [PlotSpec(f"{inst}: load [N]", _match(own, f"{inst}.load"))]
    if kind == "controller":
        return [PlotSpec(f"{inst}: force demanded [N]", _match(own, f"{inst}.U"))]
    if kind == "rig":
        return [PlotSpec(f"{inst}: load cell [N]", _match(own, f"{inst}.load_cell")),
                PlotSpec(f"{inst}: displacement [m]", _match(own, f"{inst}.x"))]
    return []


def _vehicle_plots(kinds: dict[str, str], names: list[str]) -> list[PlotSpec]:
    """Rail: one plot across instances for each quantity an engineer compares."""
    of = lambda k: [i for i, kind in kinds.items() if kind == k]  # noqa: E731
    plots = []
    if of("wheelset"):
        plots.append(PlotSpec("wheelsets: lateral displacement [m]",
                              [s for i in of("wheelset") for s in _match(names, f"{i}.cog.y.x")]))
    bodies = of("carbody") + of("bogie")
    if bodies:
        plots.append(PlotSpec("car bodies and bogies: lateral displacement [m]",
                              [s for i in bodies for s in _match(names, f"{i}.cog.y.x")]))
        plots.append(PlotSpec("yaw of bodies, bogies and wheelsets [rad]",
                              [s for i in bodies + of("wheelset") for s in _match(names, f"{i}.cog.yaw.x")]))
    if of("carbody"):
        plots.append(PlotSpec("car bodies: floor lateral acceleration [m/s²]",
                              [s for i in of("carbody") for s in _match(names, f"{i}.floor*.y.a")]))
        plots.append(PlotSpec("car bodies: floor vertical acceleration [m/s²]",
                              [s for i in of("carbody") for s in _match(names, f"{i}.floor*.z.a")]))
    if of("rail_contact"):
        plots.append(PlotSpec("contacts: ΣY [N]", [s for i in of("rail_contact") for s in _match(names, f"{i}.sumY")]))
    return plots


def plot_specs(kinds: dict[str, str], names: list[str]) -> list[PlotSpec]:
    """Every plot of the layout (plots without a logged signal left out)."""
    rail = {"wheelset", "carbody", "rail_contact"} & set(kinds.values())
    specs = _vehicle_plots(kinds, names) if rail else \
        [p for inst, kind in kinds.items() for p in _instance_plots(inst, kind, names)]
    return [p for p in specs if p.signals]


def _panel_id(k: int) -> str:
    """Plot!a, Plot!b, … Plot!ba: letters only (Foxglove's panel id is TYPE!id)."""
    letters, out = string.ascii_lowercase, ""
    k += 1
    while k:
        k, r = divmod(k - 1, 26)
        out = letters[r] + out
    return f"Plot!{out}"


def _plot_config(spec: PlotSpec, paths: dict[str, str]) -> dict:
    return {"foxglovePanelTitle": spec.title,
            "paths": [{"value": paths[s], "enabled": True, "timestampMethod": "receiveTime", "label": s}
                      for s in spec.signals],
            "showXAxisLabels": True, "showYAxisLabels": True, "showLegend": True, "legendDisplay": "floating",
            "showPlotValuesInLegend": False, "isSynced": True, "xAxisVal": "timestamp", "sidebarDimension": 240}


def _tree(ids: list[str]):
    """A balanced mosaic: halves split in rows, then columns."""
    if len(ids) == 1:
        return ids[0]
    half = (len(ids) + 1) // 2
    return {"direction": "column" if len(ids) <= 3 else "row", "splitPercentage": 100.0 * half / len(ids),
            "first": _tree(ids[:half]), "second": _tree(ids[half:])}


def layout(kinds: dict[str, str], groups: dict[str, list[str]]) -> dict:
    """The layout JSON for instances of these FMU kinds logging ``groups`` ({instance: [variables]})."""
    from cosim.logs.writer import message_paths

    paths = message_paths(groups)
    names = list(paths)
    specs = plot_specs(kinds, names)
    if not specs:
        raise CosimError("no signal to plot: none of the instances is a body, element or vehicle part cosim knows")
    config = {_panel_id(k): _plot_config(s, paths) for k, s in enumerate(specs)}
    return {"configById": config, "globalVariables": {}, "userNodes": {}, "playbackConfig": {"speed": 1},
            "layout": _tree(list(config))}


def _from_orchestration(path: Path) -> tuple[dict[str, str], dict[str, list[str]]]:
    from cosim import orchestration as _orch
    from cosim.coupling import plan as _plan

    orch = _orch.load(path)
    targets = [t.target for t in orch.track_inputs] + [s.target for s in orch.source_inputs]
    groups: dict[str, list[str]] = {}
    for full in _plan.build(orch, targets).logged:
        inst, name = full.split(".", 1)
        groups.setdefault(inst, []).append(name)
    return {i: _kind(s.get("fmu"), orch.fmus[i].model_name) for i, s in orch.raw["instances"].items()}, groups


def _from_log(path: Path) -> tuple[dict[str, str], dict[str, list[str]]]:
    from cosim.logs import stream

    data = stream(path, signals=[], attachments=True, warn=False)  # names and metadata; no message is read
    groups: dict[str, list[str]] = {}
    for full in data.names:
        inst, name = full.split(".", 1)
        groups.setdefault(inst, []).append(name)
    raw = {}
    for name, blob in data.attachments.items():  # the orchestration the run read
        if name.startswith("orchestration/"):
            raw = json.loads(blob).get("instances", {})
    fmus = json.loads(data.metadata.get("cosim", {}).get("fmus", "{}"))
    kinds = {inst: _kind(raw.get(inst, {}).get("fmu"), info.get("model", "")) for inst, info in fmus.items()}
    return kinds, groups


def _kind(fmu, model_name: str) -> str:
    """What an instance is: its built-in FMU name, or for an FMU file the built-in its model is."""
    from cosim.fmi.build import BUILTINS

    if isinstance(fmu, str) and fmu in BUILTINS:
        return fmu
    return _KIND_OF_MODEL.get(model_name, "")


_KIND_OF_MODEL = {"CosimMass": "mass", "CosimStrut": "strut", "CosimTyre": "tyre", "CosimMechatronic": "mechatronic",
                  "CosimRig": "rig", "CosimCarbody": "carbody", "CosimBogie": "bogie", "CosimWheelset": "wheelset",
                  "CosimRailContact": "rail_contact", "CosimController": "controller"}


def write(source, out) -> tuple[Path, int]:
    """Generate the layout of an orchestration (.json) or log (.mcap) into ``out``; returns (out, plots)."""
    source, out = Path(source), Path(out)
    from cosim.files import check_target, read_json, write_text

    inputs = [(source, "the file the layout is made from")]
    if source.suffix != ".mcap" and source.is_file():
        from cosim.files import named_by_orchestration

        inputs += named_by_orchestration(source, read_json(source, "orchestration"))[1:]
    check_target(out, inputs, "layout")
    kinds, groups = _from_log(source) if source.suffix == ".mcap" else _from_orchestration(source)
    doc = layout(kinds, groups)
    write_text(out, json.dumps(doc, indent=2, ensure_ascii=False) + "\n", inputs, "layout")
    return out, len(doc["configById"])
