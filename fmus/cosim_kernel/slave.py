"""Base class for cosim's pythonfmu slaves: ports, parameters, full state save.

Port convention (see the project's DESIGN notes): a body exposes outputs
``<port>.<axis>.x/.v/.a`` and an input ``<port>.<axis>.F``; a two-terminal
element exposes inputs ``<terminal>.<axis>.x/.v/.a`` and an output
``<terminal>.<axis>.F`` (the force it exerts on that terminal's body).

An element also outputs its impedance at each terminal (``<t>.<axis>.K/.C/.B`` and
cross terms ``<t>.<axis>.K_<axis2>``; see ``cosim_kernel.impedance``), and a body takes
the sum of its attachments' impedance at each port as inputs of the same names, so it
can integrate its own coupling implicitly.

Outputs are computed when read, from the current state and the current inputs,
so direct feedthrough (an inerter's force from an acceleration, a body's
acceleration from a force) is exact at every communication point.
Each output declares the inputs it depends on directly (``depends``); the
build writes them into modelDescription.xml.
"""
from __future__ import annotations

import operator
import pickle

import numpy as np
from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real, String

from . import impedance as imp

_TYPES = {float: Real, int: Integer, bool: Boolean, str: String}


class PortSlave(Fmi2Slave):
    """A slave whose variables live in plain dicts (``self.p`` parameters, ``self.u`` inputs)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.p: dict = {}
        self.u: dict = {}
        self.output_dependencies: dict[str, list[str]] = {}
        self.units: dict[str, str] = {}  # written into modelDescription.xml by the build
        self.ranges: dict[str, tuple] = {}  # parameter -> (min, max, strict): written there too
        self.arrays: dict[str, np.ndarray] = {}  # inputs kept in numpy arrays (impedance), saved with the state
        self._array_inputs: dict[str, tuple] = {}  # input name -> (array, index)
        self._array_outputs: dict[str, tuple] = {}  # output name -> (provider, index)
        self._get_plans: dict[tuple, tuple] = {}
        self._set_plans: dict[tuple, tuple] = {}
        self.time = 0.0

    # -- registration -------------------------------------------------------
    def parameter(self, name: str, start, description: str = "", unit: str | None = None):
        """A fixed parameter (set before initialisation)."""
        self.p[name] = start
        cls = _TYPES[type(start)]
        kw = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                  initial=Fmi2Initial.exact, description=description,
                  getter=lambda n=name: self.p[n], setter=lambda v, n=name: self.p.__setitem__(n, v))
        if unit:
            self.units[name] = unit
        self.register_variable(cls(name, **kw), nested=False)

    def limits(self, names, min: float | None = None, max: float | None = None, strict: bool = False) -> None:
        """The valid range of Real parameters ``names``: [min, max] (``strict``: min itself excluded).
        The build writes min and max into modelDescription.xml, cosim checks values against them
        before instantiating, and the slave refuses a value outside them at initialisation."""
        for n in names:
            self.ranges[n] = (min, max, strict)

    def check_ranges(self) -> None:
        """Refuse parameters outside their range or not finite, naming the value and the range."""
        import math

        for n, (lo, hi, strict) in self.ranges.items():
            v = self.p[n]
            unit = f" {self.units[n]}" if n in self.units else ""
            if not math.isfinite(v):
                raise ValueError(f"{n} must be a finite number, got {v}")
            if lo is not None and (v <= lo if strict else v < lo):
                raise ValueError(f"{n} must be {'>' if strict else '>='} {lo:g}{unit}, got {v:g}")
            if hi is not None and v > hi:
                raise ValueError(f"{n} must be <= {hi:g}{unit}, got {v:g}")

    def input(self, name: str, start: float = 0.0, description: str = "", unit: str | None = None):
        """A continuous real input."""
        self.u[name] = start
        kw = dict(causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                  description=description,
                  getter=lambda n=name: self.u[n], setter=lambda v, n=name: self.u.__setitem__(n, v))
        if unit:
            self.units[name] = unit
        self.register_variable(Real(name, start=start, **kw), nested=False)

    def array_input(self, name: str, array: np.ndarray, index: int, description: str = "",
                    unit: str | None = None):
        """A continuous real input whose value lives in ``array[index]`` (set straight into it)."""
        self._array_inputs[name] = (array, index)
        kw = dict(causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                  description=description, getter=lambda: float(array[index]),
                  setter=lambda v: array.__setitem__(index, v))
        if unit:
            self.units[name] = unit
        self.register_variable(Real(name, start=0.0, **kw), nested=False)

    def impedance_inputs(self, port: str, axes, pairs=(), key: str | None = None) -> list[tuple]:
        """Inputs for the impedance of what is attached at ``port`` (the sum over its elements), kept
        in the array ``self.arrays[key or port]``; returns (kind, force axis, motion axis) per entry."""
        entries = imp.names(port, axes, pairs)
        arr = self.arrays[key or port] = np.zeros(len(entries))
        for k, (name, kind, ax, ax2) in enumerate(entries):
            unit = imp.UNITS[kind] if ax == ax2 and ax in ("x", "y", "z") else None
            what = {"K": "stiffness", "C": "damping", "B": "inertance"}[kind]
            self.array_input(name, arr, k, f"{what} of the attachments at {port} ({ax} on {ax2})", unit)
        return [(kind, ax, ax2) for _, kind, ax, ax2 in entries]

    @staticmethod
    def impedance_entries(axes, pairs=(), kinds="KCB") -> list[tuple[str, str, str]]:
        """(kind, force axis, motion axis) of an element's impedance outputs at one terminal, in order."""
        return [(kind, ax, ax2) for _, kind, ax, ax2 in imp.names("", axes, pairs)
                if not (ax == ax2 and kind not in kinds)]

    def impedance_outputs(self, terminal: str, axes, vector, depends=(), pairs=(), kinds="KCB") -> None:
        """Outputs of the element's impedance at ``terminal``, the entries of ``impedance_entries(axes,
        pairs, kinds)`` [SI]: ``vector()`` returns them as one array (the element keeps it current)."""
        for k, (kind, ax, ax2) in enumerate(self.impedance_entries(axes, pairs, kinds)):
            name = f"{terminal}.{ax}.{kind}" + (f"_{ax2}" if ax2 != ax else "")
            unit = imp.UNITS[kind] if ax == ax2 and ax in ("x", "y", "z") else None
            what = {"K": "stiffness", "C": "damping", "B": "inertance"}[kind]
            self.array_output(name, vector, k, depends,
                              f"{what} seen by the body at {terminal} ({ax} force on {ax2} motion)", unit)

    def array_output(self, name: str, provider, index: int, depends=(), description: str = "",
                     unit: str | None = None):
        """A real output ``provider()[index]``: the outputs of one provider that one fmi2GetReal asks
        for are read as one numpy gather (``provider`` returns a float64 array; outputs of the same
        function, or of the same method of the same object, form one gather)."""
        self._array_outputs[name] = (provider, index)
        self.output(name, lambda: provider()[index], depends, description, unit)

    def output(self, name: str, getter, depends=(), description: str = "", unit: str | None = None,
               discrete: bool = False):
        """A real output computed by ``getter()``; ``depends`` lists the inputs it reads directly."""
        self.output_dependencies[name] = list(depends)
        kw = dict(causality=Fmi2Causality.output,
                  variability=Fmi2Variability.discrete if discrete else Fmi2Variability.continuous,
                  description=description, getter=getter)
        if unit:
            self.units[name] = unit
        self.register_variable(Real(name, **kw), nested=False)

    # -- fast batched access (pythonfmu's generic loop checks types per value) ----
    def _real_tables(self):
        get, put = {}, {}
        for vr, var in self.vars.items():
            if isinstance(var, Real):
                get[vr] = var.getter
                if var.causality == Fmi2Causality.input:
                    put[vr] = self._array_inputs.get(var.name, (self.u, var.name))
                elif var.setter is not None:
                    put[vr] = var.setter
        self._rget, self._rput = get, put
        return get, put

    def _get_plan(self, vrs: tuple) -> tuple:
        """How to answer one fmi2GetReal: the scalar getters, and per array provider its positions."""
        get = getattr(self, "_rget", None) or self._real_tables()[0]
        names = {vr: v.name for vr, v in self.vars.items()}
        scalar_pos, scalar, groups = [], [], {}
        for k, vr in enumerate(vrs):
            if vr not in get:
                raise TypeError(f"Variable with valueReference={vr} is not of type Real!")
            arr = self._array_outputs.get(names[vr])
            if arr is None:
                scalar_pos.append(k)
                scalar.append(get[vr])
            else:
                prov = arr[0]  # a bound method is a new object at each attribute access: key by what it binds
                key = (id(getattr(prov, "__self__", None)), getattr(prov, "__func__", prov))
                pos, idx = groups.setdefault(key, (prov, [], []))[1:]
                pos.append(k)
                idx.append(arr[1])
        if not groups:
            return scalar, None
        if not scalar and len(groups) == 1:  # one provider: one gather straight into the list
            (prov, _, idx), = groups.values()
            return prov, np.array(idx, int)
        return (np.array(scalar_pos, int), scalar,
                [(prov, np.array(pos, int), np.array(idx, int)) for prov, pos, idx in groups.values()], len(vrs))

    def get_real(self, vrs):
        key = tuple(vrs)
        plan = self._get_plans.get(key)
        if plan is None:
            plan = self._get_plans[key] = self._get_plan(key)
        if len(plan) == 2:
            if plan[1] is None:  # scalar getters only
                return [float(g()) for g in plan[0]]
            return plan[0]()[plan[1]].tolist()  # one provider
        scalar_pos, scalar, groups, n = plan
        out = np.empty(n)
        if scalar:
            out[scalar_pos] = [g() for g in scalar]
        for provider, pos, idx in groups:
            out[pos] = provider()[idx]
        return out.tolist()

    def _set_plan(self, vrs: tuple) -> tuple:
        """How to apply one fmi2SetReal: dict entries, numpy-array groups, setter functions."""
        put = getattr(self, "_rput", None) or self._real_tables()[1]
        entries, groups, setters = {}, {}, []
        for k, vr in enumerate(vrs):
            target = put.get(vr)
            if target is None:
                raise TypeError(f"Variable with valueReference={vr} is not a settable Real!")
            if type(target) is not tuple:
                setters.append((target, k))
            elif isinstance(target[0], np.ndarray):
                pos, idx = groups.setdefault(id(target[0]), (target[0], [], []))[1:]
                pos.append(k)
                idx.append(target[1])
            else:
                d = entries.setdefault(id(target[0]), (target[0], [], []))
                d[1].append(target[1])
                d[2].append(k)
        # per dict: its keys and how to pick their values (one dict.update, no Python loop per value)
        updates = [(d, tuple(names), None if pos == list(range(len(vrs))) else operator.itemgetter(*pos)
                    if len(pos) > 1 else (lambda v, k=pos[0]: (v[k],)))
                   for d, names, pos in entries.values()]
        return updates, [(a, np.array(pos, int), np.array(idx, int)) for a, pos, idx in groups.values()], setters

    def set_real(self, vrs, values):
        key = tuple(vrs)
        plan = self._set_plans.get(key)
        if plan is None:
            plan = self._set_plans[key] = self._set_plan(key)
        updates, groups, setters = plan
        for d, names, pick in updates:
            d.update(zip(names, values if pick is None else pick(values)))
        if groups:
            vals = np.asarray(values, dtype=float)
            for arr, pos, idx in groups:
                arr[idx] = vals[pos]
        for f, k in setters:
            f(values[k])

    # -- lifecycle -----------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.time = float(start_time)

    def enter_initialization_mode(self):
        self.check_ranges()
        self.initialise()

    def exit_initialization_mode(self):
        self.initialise()

    def initialise(self):
        """Apply parameters and start inputs; called on entering and on leaving
        initialisation mode, so it must be idempotent (override)."""

    # -- state ---------------------------------------------------------------
    def internal_state(self) -> dict:
        """Everything besides parameters and inputs that defines the slave (override)."""
        return {}

    def restore_internal_state(self, state: dict):
        """Inverse of ``internal_state`` (override)."""

    def _get_fmu_state(self):
        # parameters and inputs are flat dicts of scalars and strings: a shallow copy is a full copy;
        # internal_state() returns copies of anything mutable
        return {"p": dict(self.p), "u": dict(self.u), "time": self.time, "internal": self.internal_state(),
                "arrays": {k: a.copy() for k, a in self.arrays.items()}}

    def _set_fmu_state(self, state):
        self.p.update(state["p"])
        self.u.update(state["u"])
        self.time = state["time"]
        for k, a in state.get("arrays", {}).items():
            self.arrays[k][:] = a
        self.restore_internal_state(state["internal"])  # restore_internal_state copies what it keeps

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return pickle.dumps(state)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        return pickle.loads(state)
