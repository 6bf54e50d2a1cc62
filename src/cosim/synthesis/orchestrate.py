"""``cosim synthesize --into``: a realisation written into an orchestration's strut or mechatronic unit."""
from __future__ import annotations

import json
from pathlib import Path

from cosim.errors import CosimError
from cosim.files import check_target, named_by_orchestration, read_json, relocate_orchestration, write_text

STRUT_ELEMENTS = ("k", "k2", "k3", "c", "c2", "c3", "b", "b2", "b3")


def write_into(path, out, instance: str, network: str, values: dict | None = None, read=()) -> str:
    """Put a mechanical network (``network`` expression and element ``values``) into the strut
    ``instance``, or an electrical netlist (``values`` None) into the mechatronic unit's ``circuit1``;
    write the orchestration to ``out``.  ``read``: the command's other inputs, (path, what) pairs, which
    ``out`` may not be either (the log a function was fitted from).  Returns what was set, as text."""
    path, out = Path(path), Path(out)
    raw = read_json(path, "orchestration")
    inputs = [*named_by_orchestration(path, raw), *read]
    check_target(out, inputs, "orchestration")
    spec = raw.get("instances", {}).get(instance)
    want = "strut" if values is not None else "mechatronic"
    if spec is None or spec.get("fmu") != want:
        raise CosimError(f"{path}: instances.{instance}: expected a '{want}' FMU instance for a "
                         f"{'mechanical network' if values is not None else 'circuit'} (name it with --instance)")
    params = spec.setdefault("parameters", {})
    if values is not None:
        params.update({n: 0.0 for n in STRUT_ELEMENTS}, network=network, mode="passive")
        params.update(values)
        done = f"{instance}.network = {network!r}, " + ", ".join(f"{n} = {v:.6g}" for n, v in values.items())
    else:
        params["circuit1"] = network
        params.pop("schedule", None)
        done = f"{instance}.circuit1 = {network!r}"
    relocate_orchestration(raw, path, out)
    write_text(out, json.dumps(raw, indent=2) + "\n", inputs, "orchestration")
    return done
