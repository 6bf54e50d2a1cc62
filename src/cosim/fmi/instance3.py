"""One live FMI 3.0 co-simulation instance over fmpy, with the interface of :class:`FmuInstance`.

Instantiated without event mode and without early return: the FMU handles its time and state
events inside ``fmi3DoStep``, which is what a fixed-step master needs (clocks and scheduled
execution are refused when the model description is read).  Values cross in the master's float64
buffer: one ``fmi3Set<Type>``/``fmi3Get<Type>`` per FMI type, an array always set and got whole
(FMI 3.0 allows nothing else), its elements scattered to and gathered from their buffer slots.
"""
from __future__ import annotations

import ctypes

import numpy as np
from fmpy.fmi3 import FMU3Slave

from cosim.errors import CosimError
from cosim.fmi.extract import extracted
from cosim.fmi.instance import FmuInstance, load_slave, register_live
from cosim.fmi.model import FLOAT32_MAX, INT_RANGE, FmuInfo, flatten

_CTYPES = {"Float64": ctypes.c_double, "Float32": ctypes.c_float, "Int8": ctypes.c_int8, "UInt8": ctypes.c_uint8,
           "Int16": ctypes.c_int16, "UInt16": ctypes.c_uint16, "Int32": ctypes.c_int32, "UInt32": ctypes.c_uint32,
           "Int64": ctypes.c_int64, "UInt64": ctypes.c_uint64, "Boolean": ctypes.c_bool,
           "Enumeration": ctypes.c_int64}
_CALL = {t: t for t in _CTYPES} | {"Enumeration": "Int64"}
_PY = {"Float64": float, "Float32": float, "Boolean": bool, "String": str}


class Fmu3Instance(FmuInstance):
    """A live instance of an FMI 3.0 co-simulation FMU."""

    STATE_CALLS = ("fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState")
    CALL_NAMES = {"set": "fmi3Set<Type>", "get": "fmi3Get<Type>", "doStep": "fmi3DoStep"}

    def __init__(self, name: str, info: FmuInfo):
        super().__init__(name, info)
        self._arrays: dict[int, np.ndarray] = {}  # vr -> the array's values as last set (parameters)
        self._stores: dict[int, object] = {}  # vr -> the ctypes array of that array's values (inputs)
        self._start = self._stop = 0.0
        self.on_terminate = None  # called (instance, t) when the FMU asks to end the simulation

    # -- lifecycle -----------------------------------------------------------
    def instantiate(self) -> None:
        info = self.info
        info.check_binary()
        self._slave = load_slave(FMU3Slave, info, str(extracted(info.path)), self.name)
        register_live(self)
        self._call("fmi3InstantiateCoSimulation", lambda: self._slave.instantiate(
            loggingOn=True, eventModeUsed=False, earlyReturnAllowed=False, logMessage=self._log3))
        self.component = self._slave.component
        self._comp = ctypes.c_void_p(self.component)
        dll = self._slave.dll
        self._fn = {}
        for t in set(_CALL.values()):
            for op in ("Set", "Get"):
                f = dll[f"fmi3{op}{t}"]
                f.restype = ctypes.c_int
                self._fn[f"{op}{t}"] = f
        for n in ("fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState", "fmi3DoStep"):
            self._fn[n] = dll[n]
            self._fn[n].restype = ctypes.c_int
        self._fn["fmi3DoStep"].argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool] + \
            [ctypes.c_void_p] * 4
        self._flags = [ctypes.c_bool() for _ in range(3)]
        self._last = ctypes.c_double()
        self._flag_ptrs = [ctypes.addressof(f) for f in self._flags] + [ctypes.addressof(self._last)]

    def _log3(self, env, status, category, message):
        text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
        self.messages.append(text.strip())

    def setup(self, start: float, stop: float) -> None:
        self._start, self._stop = start, stop  # FMI 3.0 passes them on entering initialisation

    def enter_initialization(self) -> None:
        self._call("fmi3EnterInitializationMode",
                   lambda: self._slave.enterInitializationMode(startTime=self._start, stopTime=self._stop))

    def exit_initialization(self) -> None:
        self._call("fmi3ExitInitializationMode", self._slave.exitInitializationMode)

    def terminate(self) -> None:
        """fmi3Terminate, then fmi3FreeInstance (the library stays loaded)."""
        self._unregister()
        if self._slave is not None:
            try:
                self._slave.terminate()
            except Exception:  # noqa: BLE001 - best effort at shutdown
                pass
            try:
                self._slave.fmi3FreeInstance(self._slave.component)
            except Exception:  # noqa: BLE001
                pass
            self._slave = None

    def terminated_at(self) -> float | None:
        return None  # FMI 3.0 says so in fmi3DoStep's terminateSimulation (on_terminate)

    # -- variables by name (set-up time) -------------------------------------------
    def set_parameter(self, name: str, value) -> None:
        info = self.info
        try:
            if name in info.arrays:
                first = info.variables[info.arrays[name][0]]
                flat = np.array(flatten(value), dtype=object)
                if len(flat) != first.size:
                    raise CosimError(f"{self.name}.{name}: expected {first.size} values, got {len(flat)}")
                self._set(first.fmi_type, first.vr, list(flat))
                self._arrays[first.vr] = flat
                return
            v = info.variables[name]
            if v.element is not None:
                values = self._arrays.setdefault(v.vr, np.array(self.array_values(name), dtype=object))
                values[v.element] = value
                self._set(v.fmi_type, v.vr, list(values))
            else:
                self._set(v.fmi_type, v.vr, [value])
        except CosimError:
            raise
        except Exception:  # noqa: BLE001
            raise CosimError(f"{self.name}.{name}: setting {value!r} failed: {self.last_message()}") from None

    def array_values(self, element: str) -> list:
        """The values of the array ``element`` belongs to: as last set, else its start values."""
        v = self.info.variables[element]
        if v.vr in self._arrays:
            return list(self._arrays[v.vr])
        return [self.info.variables[e].start for e in self.info.arrays[element[:element.rindex("[")]]]

    def _set(self, fmi_type: str, vr: int, values: list) -> None:
        if fmi_type == "Binary":
            raise CosimError(f"{self.name}: Binary variables cannot be set by cosim")
        conv = _PY.get(fmi_type, int)
        getattr(self._slave, f"set{_CALL.get(fmi_type, fmi_type)}")([vr], [conv(x) for x in values])

    def get(self, name: str):
        v = self.info.variables[name]
        t = "Int64" if v.fmi_type == "Enumeration" else v.fmi_type
        values = getattr(self._slave, f"get{t}")([v.vr], nValues=v.size) if t != "String" else \
            self._slave.getString([v.vr])
        x = values[v.element or 0]
        return x.decode() if isinstance(x, bytes) else x

    # -- hot loop ------------------------------------------------------------
    def bind(self, names: list[str], buffer: np.ndarray, offset: int):
        """A :class:`Binding3` for ``names`` ↔ ``buffer[offset:offset+len(names)]``, as (binding, n, None)."""
        return Binding3(self, names, buffer, offset), len(names), None

    def raw(self):
        """(instance, set, get, doStep) with the FMI 2.0-shaped signatures the master calls."""
        step, flags, last = self._fn["fmi3DoStep"], self._flag_ptrs, self._flags

        def f_set(comp, binding, n, p):
            return binding.set()

        def f_get(comp, binding, n, p):
            return binding.get()

        def f_step(comp, t, h, no_prior):
            status = step(comp, t, h, bool(no_prior), *flags)
            if status <= 2 and last[1].value and self.on_terminate is not None:  # OK, Warning or Discard
                self.on_terminate(self.name, self._last.value)
                return 0
            return status

        return self._comp, f_set, f_get, f_step


# [low, high) of each integer call type after rounding (exact as float64), Float32's finite range
_RANGE = {t: (float(lo), float(hi + 1)) for t, (lo, hi) in INT_RANGE.items()} | {
    "Float32": (-FLOAT32_MAX, np.nextafter(FLOAT32_MAX, np.inf))}


def _filled(t: str, values: list):
    """A ctypes array of call type ``t`` holding ``values`` (None: 0)."""
    out = (_CTYPES[t] * len(values))()
    for k, x in enumerate(values):
        out[k] = (bool(x) if t == "Boolean" else x) if x is not None else 0
    return out


class Binding3:
    """A batched get/set between an FMI 3.0 instance and a float64 buffer ``buffer[offset:…]``.

    Scalars: one call per FMI type (whole Float64 scalars on consecutive slots handed over as a
    pointer into the buffer, no copy).  Arrays: one call per array over the instance's one store of
    its values, shared by every binding of the instance, so elements this binding does not own keep
    what another binding or the orchestration set (FMI 3.0 sets an array only whole).  An integer
    value outside its FMI type's range is refused (status 3, the FMU's last message says which)."""

    def __init__(self, fmu: Fmu3Instance, names: list[str], buffer: np.ndarray, offset: int):
        self.fmu = fmu
        self.view = buffer[offset:offset + len(names)]
        self.comp = fmu._comp
        scalars: dict[str, list] = {}  # call type -> [(slot, name)]
        arrays: dict[int, list] = {}  # vr -> [(slot, element)]
        for slot, n in enumerate(names):
            v = fmu.info.variables[n]
            if v.type not in ("Real", "Integer", "Enumeration", "Boolean"):
                raise CosimError(f"{fmu.name}.{n}: {v.fmi_type} variables cannot be connected")
            if v.element is None:
                scalars.setdefault(_CALL[v.fmi_type], []).append((slot, n))
            else:
                arrays.setdefault(v.vr, [n]).append((slot, v.element, n))
        self.groups = [self._scalar_group(t, members) for t, members in scalars.items()]
        self.groups += [self._array_group(vr, owned[0], owned[1:]) for vr, owned in arrays.items()]

    def _scalar_group(self, t: str, members: list) -> tuple:
        fmu = self.fmu
        slots = np.array([s for s, _ in members], dtype=int)
        names = [n for _, n in members]
        vrs = (ctypes.c_uint * len(names))(*[fmu.info.variables[n].vr for n in names])
        direct = t == "Float64" and np.array_equal(slots, np.arange(slots[0], slots[0] + len(slots)))
        if direct:
            values = (ctypes.c_double * len(names)).from_address(self.view.ctypes.data + 8 * int(slots[0]))
        else:
            values = _filled(t, [fmu.info.variables[n].start for n in names])
        flat = np.arange(len(names))
        return self._group(t, slots, flat, vrs, values, direct, names)

    def _array_group(self, vr: int, name: str, owned: list) -> tuple:
        fmu = self.fmu
        v = fmu.info.variables[name]
        t = _CALL[v.fmi_type]
        if vr not in fmu._stores:
            fmu._stores[vr] = _filled(t, fmu.array_values(name))
        values = fmu._stores[vr]
        slots = np.array([s for s, _, _ in owned], dtype=int)
        flat = np.array([e for _, e, _ in owned], dtype=int)
        return self._group(t, slots, flat, (ctypes.c_uint * 1)(vr), values, False, [n for _, _, n in owned])

    def _group(self, t, slots, flat, vrs, values, direct, names) -> tuple:
        fmu = self.fmu
        arr = np.ctypeslib.as_array(values) if t != "Boolean" else None
        lo, hi = _RANGE.get(t, (-np.inf, np.inf))  # t is the call type (Enumeration calls Int64)
        return (t, slots, flat, vrs, ctypes.c_size_t(len(vrs)), values, arr, ctypes.c_size_t(len(values)),
                fmu._fn[f"Set{t}"], fmu._fn[f"Get{t}"], direct, names, lo, hi)

    def set(self) -> int:
        status = 0
        for t, slots, flat, vrs, nvr, values, arr, total, f_set, _, direct, names, lo, hi in self.groups:
            if not direct:
                v = self.view[slots]
                if t == "Boolean":
                    for k, x in zip(flat, v):
                        values[k] = bool(x != 0.0)
                elif t == "Float64":
                    arr[flat] = v
                else:
                    r = v if t == "Float32" else np.rint(v)
                    if not (np.all(r >= lo) and np.all(r < hi)):
                        return self._out_of_range(t, v, names, lo, hi)
                    arr[flat] = r
            status = max(status, f_set(self.comp, vrs, nvr, values, total))
        return status

    def _out_of_range(self, t: str, v, names, lo, hi) -> int:
        r = v if t == "Float32" else np.rint(v)
        k = int(np.argmax(~((r >= lo) & (r < hi))))
        self.fmu.messages.append(f"{names[k]} = {v[k]:.17g} is outside the range of {t} "
                                 f"({lo:.17g} to {hi if t == 'Float32' else hi - 1:.17g})")
        return 3

    def get(self) -> int:
        status = 0
        for t, slots, flat, vrs, nvr, values, arr, total, _, f_get, direct, *_ in self.groups:
            status = max(status, f_get(self.comp, vrs, nvr, values, total))
            if direct:
                continue
            if t == "Boolean":
                self.view[slots] = [1.0 if values[k] else 0.0 for k in flat]
            else:
                self.view[slots] = arr[flat]
        return status
