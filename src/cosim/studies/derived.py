"""Derived summary columns: arithmetic of a run's parameters, known before the run.

In BATCH.json::

    "derived": {"primary_yaw_stiffness": "2 * bogie1.b1**2 * p1l.k_x"}

An expression holds numbers, ``+ - * / **``, parentheses and parameters ``instance.param``.  A
parameter takes the run's own value (its case, grid and sample values, instance globs such as
``p[1-4][lr].k_x`` included, the last one applied winning), else the base orchestration's, else
the FMU's default.  Each name becomes a summary column next to the run's values, so a study can
report a design quantity (003: a layout's primary yaw stiffness 2·b1²·k_x [N·m/rad]) beside
the metrics it explains.
"""
from __future__ import annotations

import ast
import math
import operator

from cosim import orchestration as _orch
from cosim.errors import CosimError
from cosim.studies.runs import is_json_path

_BINARY = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
           ast.Pow: operator.pow}
_UNARY = {ast.USub: operator.neg, ast.UAdd: operator.pos}


def _parameters(node, where: str, out: list) -> None:
    """Check ``node`` holds only what an expression may; collect its (instance, param) pairs."""
    if isinstance(node, ast.Expression):
        _parameters(node.body, where, out)
    elif isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        _parameters(node.left, where, out)
        _parameters(node.right, where, out)
    elif isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
        _parameters(node.operand, where, out)
    elif isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        pass
    elif isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
        out.append((node.value.id, node.attr))
    else:
        raise CosimError(f"{where}: {ast.unparse(node)!r} is not allowed; expected numbers, + - * / **, "
                         f"parentheses and parameters INSTANCE.PARAM")


def parse(expr, base, where: str) -> ast.Expression:
    """Parse and check an expression against the base orchestration's instances and parameters."""
    if not isinstance(expr, str):
        raise CosimError(f"{where}: expected an expression such as \"2 * bogie1.b1**2 * p1l.k_x\", got {expr!r}")
    if len(expr) > 10_000:
        raise CosimError(f"{where}: an expression of {len(expr)} characters is too long (at most 10 000)")
    try:
        tree = ast.parse(expr, mode="eval")
        pairs: list = []
        _parameters(tree, where, pairs)
    except (SyntaxError, ValueError):
        raise CosimError(f"{where}: {expr[:80]!r} is not an arithmetic expression of INSTANCE.PARAM") from None
    except (RecursionError, MemoryError):
        raise CosimError(f"{where}: the expression is nested too deep") from None
    for inst, param in pairs:
        if inst not in base.instances:
            raise CosimError(f"{where}: {inst}.{param}: no instance {inst!r}; instances are "
                             f"{', '.join(base.instances)}")
        v = base.fmus[inst].variables.get(param)
        if v is None or v.causality != "parameter":
            params = [n for n, x in base.fmus[inst].variables.items() if x.causality == "parameter"]
            raise CosimError(f"{where}: {inst}.{param}: {inst!r} has no parameter {param!r}; its parameters "
                             f"are {', '.join(params)}")
    return tree


def parameter(run_values: dict, base, inst: str, param: str, where: str) -> float:
    """The value ``inst.param`` has in a run with ``run_values``."""
    value, found = None, False
    for key, v in run_values.items():
        head, _, p = key.partition(".")
        if p == param and not is_json_path(key, base.raw) and inst in _orch.match_instances(head, base.instances):
            value, found = v, True
    if not found:
        value = base.parameters(inst).get(param, base.fmus[inst].variables[param].start)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CosimError(f"{where}: {inst}.{param} is {value!r} in this run; expected a number")
    return float(value)


def evaluate(tree: ast.Expression, run_values: dict, base, where: str) -> float:
    """Value of a parsed expression for one run."""
    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.BinOp):
            return _BINARY[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.UnaryOp):
            return _UNARY[type(node.op)](ev(node.operand))
        if isinstance(node, ast.Constant):
            return float(node.value)
        return parameter(run_values, base, node.value.id, node.attr, where)

    try:
        value = ev(tree)
        if isinstance(value, complex):  # a negative number to a fractional power
            raise CosimError(f"{where}: the value is the complex number {value:.6g} for the run with values "
                             f"{run_values}; expected a real number")
        value = float(value)
    except ZeroDivisionError:
        raise CosimError(f"{where}: division by zero for the run with values {run_values}") from None
    except (OverflowError, RecursionError):
        raise CosimError(f"{where}: the value overflows (beyond ±1.8e308) for the run with values "
                         f"{run_values}") from None
    if not math.isfinite(value):
        raise CosimError(f"{where}: the value is {value} for the run with values {run_values}; expected a "
                         f"finite number")
    return value
