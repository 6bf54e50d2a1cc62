"""``cosim design lq``: the LQ gains of an orchestration's controller, written into a copy of it."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cosim.control import lq
from cosim.errors import CosimError
from cosim.files import check_target, named_by_orchestration, read_json, relocate_orchestration, write_text


def _number(raw: dict, path: Path, inst: str, name: str) -> float:
    spec = raw["instances"].get(inst)
    if spec is None:
        raise CosimError(f"{path}: instances: no instance {inst!r} (name it with --{_OPTION[name]})")
    value = spec.get("parameters", {}).get(name)
    if not isinstance(value, (int, float)) or isinstance(value, bool) or value <= 0:
        raise CosimError(f"{path}: instances.{inst}.parameters.{name}: expected a positive number, got {value!r}")
    return float(value)


_OPTION = {"m": "sprung/--unsprung", "k": "tyre"}


def design(path, out, controller: str = "controller", sprung: str = "body", unsprung: str = "wheel",
           tyre: str = "tyre", strut: str = "strut", weights=lq.WEIGHTS) -> tuple[lq.Gains, dict]:
    """Gains for the controller's law (``lq``: k_f1..k_f4, ``cvd``: k_l1..k_l3 and the spring k),
    from the masses and tyre of the orchestration; writes the orchestration with them to ``out``."""
    path, out = Path(path), Path(out)
    raw = read_json(path, "orchestration")
    inputs = named_by_orchestration(path, raw)
    check_target(out, inputs, "orchestration")
    ctrl = raw.get("instances", {}).get(controller)
    if ctrl is None or ctrl.get("fmu") != "controller":
        raise CosimError(f"{path}: instances.{controller}: expected a 'controller' FMU instance "
                         f"(name it with --controller)")
    car = lq.QuarterCar(_number(raw, path, sprung, "m"), _number(raw, path, unsprung, "m"),
                        _number(raw, path, tyre, "k"))
    params = ctrl.setdefault("parameters", {})
    law = params.get("law", "lq")
    strut_params = raw["instances"].get(strut, {}).get("parameters", {})
    if law == "lq":
        gains = _solved(lq.active_gains, car, weights, path, law)
        passive = {n: strut_params.get(n) for n in ("k", "c") if strut_params.get(n)}
        if passive:  # the design assumes the actuator replaces spring and damper
            import warnings

            warnings.warn(f"{path}: instances.{strut}: the active design assumes the actuator alone (eq. 9); "
                          f"the strut still has {', '.join(f'{n} = {v:g}' for n, v in passive.items())}, which "
                          f"the gains do not account for", stacklevel=2)
    elif law == "cvd":
        if "k" not in strut_params:
            raise CosimError(f"{path}: instances.{strut}.parameters.k: the CVD subtracts the passive spring; "
                             f"name the strut with --strut (no instance {strut!r} with a spring k)")
        gains = _solved(lq.limited_gains, car, weights, path, law)
        params["k"] = strut_params["k"]
    else:
        raise CosimError(f"{path}: instances.{controller}.parameters.law: {law!r} has no LQ gains; "
                         f"expected 'lq' (active) or 'cvd'")
    if not np.isfinite(gains.cost):
        raise CosimError(f"no stabilising {law} gains for weights tyre {weights[0]:g}, working space {weights[1]:g} "
                         f"(the closed loop has a pole at {max(p.real for p in gains.poles):+.3g} 1/s); try other "
                         f"weights")
    params.update({n: round(v, 4) for n, v in gains.as_parameters().items()})
    ctrl["description"] = (f"{law} gains from cosim design lq: weights tyre {weights[0]:g}, working space "
                           f"{weights[1]:g} 1/s^4 on m_s {car.m_s:g} kg, m_u {car.m_u:g} kg, k_t {car.k_t:g} N/m")
    relocate_orchestration(raw, path, out)
    write_text(out, json.dumps(raw, indent=2) + "\n", inputs, "orchestration")
    return gains, params


def _solved(design, car, weights, path, law: str):
    """``design(car, weights)``, with a Riccati equation that has no finite solution (weights or masses
    too far apart for double precision) one line."""
    try:
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):  # judged by the result instead
            return design(car, weights)
    except (np.linalg.LinAlgError, ValueError, ZeroDivisionError):
        raise CosimError(f"{path}: no finite {law} gains for m_s {car.m_s:g} kg, m_u {car.m_u:g} kg, k_t "
                         f"{car.k_t:g} N/m with weights tyre {weights[0]:g}, working space {weights[1]:g} "
                         f"1/s^4: the Riccati equation cannot be solved in double precision") from None
