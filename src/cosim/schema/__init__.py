"""The JSON Schemas of cosim's files, and the one way a file's mistake against them is told.

``orchestration.schema.json`` (a run), ``batch.schema.json`` and ``optimize.schema.json`` (studies,
sharing ``study.schema.json``'s definitions).  :func:`check` validates a file's JSON and raises one
line naming the file, the JSON path and what was expected; :func:`unknown_keys` is the sentence
every check of keys uses, the schemas' and the few that depend on another value.
"""
from __future__ import annotations

import json
import re
from functools import cache
from importlib.resources import files

import jsonschema
from referencing import Registry
from referencing.jsonschema import DRAFT202012

from cosim.errors import CosimError, clip, shown

SCHEMAS = ("orchestration", "batch", "optimize", "study")
_URI = "https://cosim.invalid/schema/"
_COUNTS = {"maxItems": "items", "maxProperties": "keys"}
_BOUNDS = {"exclusiveMinimum": ">", "minimum": ">=", "maximum": "<=", "exclusiveMaximum": "<"}


@cache
def schema(name: str) -> dict:
    """The JSON Schema ``name`` (one of :data:`SCHEMAS`) as a dict."""
    return json.loads(files(__name__).joinpath(f"{name}.schema.json").read_text())


@cache
def _validator(name: str) -> jsonschema.Draft202012Validator:
    registry = Registry().with_resources(
        (f"{_URI}{n}.schema.json", DRAFT202012.create_resource(schema(n))) for n in SCHEMAS)
    return jsonschema.Draft202012Validator(schema(name), registry=registry)


def check(instance, name: str, where) -> None:
    """Raise the first (outermost) mistake of ``instance`` against schema ``name`` as one line
    starting with ``where`` (the file)."""
    _top_counts(instance, schema(name), where)  # before validating 10⁵ items one by one
    errors = sorted(_validator(name).iter_errors(instance),
                    key=lambda e: (len(list(e.absolute_path)), str(list(e.absolute_path))))
    if errors:
        raise CosimError(f"{where}: {message(errors[0])}")


def _top_counts(instance, sch: dict, where) -> None:
    """The counts (maxItems, maxProperties) of the top-level values, checked first."""
    if not isinstance(instance, dict):
        return
    for key, prop in sch.get("properties", {}).items():
        value = instance.get(key)
        for bound in _COUNTS:
            if isinstance(value, (list, dict)) and bound in prop and len(value) > prop[bound]:
                raise CosimError(f"{where}: {key}: expected at most {prop[bound]:,} {_COUNTS[bound]}, "
                                 f"got {len(value):,}")


def unknown_keys(where: str, extra, allowed) -> str:
    """The sentence for keys a JSON object may not have."""
    extra = sorted(map(str, extra))
    keys = ", ".join(shown(k, 30) for k in extra[:5]) + (f" and {len(extra) - 5} more" if len(extra) > 5 else "")
    return f"{where}: unknown key(s) {keys}; expected one of {', '.join(sorted(allowed))}"


def json_path(parts) -> str:
    """``instances.body.parameters.m``, ``connections[3].to``; a key that is not a plain name is
    quoted (``instances["a b"]``), so the path stays one line."""
    out = ""
    for p in parts:
        if isinstance(p, int):
            out += f"[{p}]"
        elif re.fullmatch(r"[A-Za-z0-9_*?.\-]+", str(p)):
            out += f".{p}" if out else str(p)
        else:
            out += f"[{json.dumps(str(p))}]"
    return out or "(top level)"


def message(err: jsonschema.ValidationError) -> str:
    """One schema error as ``json.path: what was expected``."""
    where = json_path(err.absolute_path)
    if err.validator == "additionalProperties" and isinstance(err.instance, dict):
        allowed = err.schema.get("properties", {})
        return unknown_keys(where, set(err.instance) - set(allowed), allowed)
    if err.validator in _BOUNDS:
        return f"{where}: expected a number {_BOUNDS[err.validator]} {err.validator_value:g}, got {shown(err.instance)}"
    if err.validator == "enum":
        return f"{where}: {shown(err.instance)} is not one of {', '.join(map(str, err.validator_value))}"
    if err.validator in _COUNTS and isinstance(err.instance, (list, dict)):
        return f"{where}: expected at most {err.validator_value:,} {_COUNTS[err.validator]}, got {len(err.instance):,}"
    if err.validator == "maxLength":
        return f"{where}: {shown(err.instance)} is longer than {err.validator_value} characters"
    if err.validator == "pattern":
        return f"{where}: {shown(err.instance)} does not match {err.validator_value}"
    if err.validator == "type":
        kinds = err.validator_value if isinstance(err.validator_value, list) else [err.validator_value]
        return f"{where}: expected {' or '.join(kinds)}, got {shown(err.instance)}"
    if err.validator == "anyOf" and err.context and all(e.validator == "required" for e in err.context):
        return f"{where}: expected at least one of {', '.join(e.validator_value[0] for e in err.context)}"
    if err.validator in ("oneOf", "anyOf") and err.context:
        depth = len(err.absolute_path)
        wrong_type = [e for e in err.context if e.validator == "type" and len(e.absolute_path) == depth]
        if len(wrong_type) == len(err.context):  # no branch had the value's type
            kinds = [k for e in wrong_type for k in (e.validator_value if isinstance(e.validator_value, list)
                                                     else [e.validator_value])]
            return f"{where}: expected {' or '.join(dict.fromkeys(kinds))}, got {shown(err.instance)}"
        branch = [e for e in err.context if e not in wrong_type]  # the branches of the value's type
        best = min(branch, key=lambda e: len(e.absolute_path))
        if best.validator == "additionalProperties" and isinstance(best.instance, dict):
            return message(best)
        return message(best) if best.validator in ("type", "enum", *_BOUNDS, *_COUNTS) else \
            f"{json_path(best.absolute_path)}: {clip(best.message, 160)}"
    if err.validator == "not" and isinstance(err.instance, dict):
        return f"{where}: expected at most one of {', '.join(err.validator_value.get('required', []))}"
    return f"{where}: {clip(err.message, 160)}"
