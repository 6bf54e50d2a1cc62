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
from cosim.fmi.instance import FmuInstance, register_live
from cosim.fmi.model import FmuInfo

_CTYPES = {"Float64": ctypes.c_double, "Float32": ctypes.c_float, "Int8": ctypes.c_int8, "UInt8": ctypes.c_uint8,
           "Int16": ctypes.c_int16, "UInt16": ctypes.c_uint16, "Int32": ctypes.c_int32, "UInt32": ctypes.c_uint32,
           "Int64": ctypes.c_int64, "UInt64": ctypes.c_uint64, "Boolean": ctypes.c_bool,
           "Enumeration": ctypes.c_int64}
_CALL = {t: t for t in _CTYPES} | {"Enumeration": "Int64"}
_PY = {"Float64": float, "Float32": float, "Boolean": bool, "String": str}


class Fmu3Instance(FmuInstance):
    """A live instance of an FMI 3.0 co-simulation FMU."""

    def __init__(self, name: str, info: FmuInfo):
        super().__init__(name, info)
        self._arrays: dict[int, np.ndarray] = {}  # vr -> the array's values as last set (parameters)
        self._start = self._stop = 0.0

    # -- lifecycle -----------------------------------------------------------
    def instantiate(self) -> None:
        info = self.info
        self._slave = FMU3Slave(guid=info.guid, unzipDirectory=str(extracted(info.path)),
                                modelIdentifier=info.identifier, instanceName=self.name)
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
                self._slave.fmi3FreeInstance(self._slave.component)
            except Exception:  # noqa: BLE001 - best effort at shutdown
                pass
            self._slave = None

    @staticmethod
    def call_name(generic: str) -> str:
        return {"fmi2SetReal": "fmi3Set<Type>", "fmi2GetReal": "fmi3Get<Type>",
                "fmi2DoStep": "fmi3DoStep"}.get(generic, generic)

    # -- variables by name (set-up time) -------------------------------------------
    def set_parameter(self, name: str, value) -> None:
        info = self.info
        try:
            if name in info.arrays:
                first = info.variables[info.arrays[name][0]]
                flat = np.ravel(np.asarray(value, dtype=object))
                if len(flat) != first.size:
                    raise CosimError(f"{self.name}.{name}: expected {first.size} values, got {len(flat)}")
                self._set(first.fmi_type, first.vr, list(flat))
                self._arrays[first.vr] = flat
                return
            v = info.variables[name]
            if v.element is not None:
                values = self._array(v)
                values[v.element] = value
                self._set(v.fmi_type, v.vr, list(values))
            else:
                self._set(v.fmi_type, v.vr, [value])
        except CosimError:
            raise
        except Exception:  # noqa: BLE001
            raise CosimError(f"{self.name}.{name}: setting {value!r} failed: {self.last_message()}") from None

    def _array(self, v) -> np.ndarray:
        if v.vr not in self._arrays:
            names = [n for n, w in self.info.variables.items() if w.vr == v.vr and w.fmi_type == v.fmi_type]
            self._arrays[v.vr] = np.array([self.info.variables[n].start for n in names], dtype=object)
        return self._arrays[v.vr]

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
            if status <= 1 and last[1].value:
                self.messages.append(f"the FMU asked to terminate the simulation at t = {self._last.value:g} s")
                return 3
            return status

        return self._comp, f_set, f_get, f_step

    # -- state -----------------------------------------------------------------
    def get_state(self) -> ctypes.c_void_p:
        state = ctypes.c_void_p()
        if self._fn["fmi3GetFMUState"](self._comp, ctypes.byref(state)) > 1:
            raise CosimError(f"{self.name}: fmi3GetFMUState failed: {self.last_message()}")
        return state

    def set_state(self, state: ctypes.c_void_p) -> None:
        if self._fn["fmi3SetFMUState"](self._comp, state) > 1:
            raise CosimError(f"{self.name}: fmi3SetFMUState failed: {self.last_message()}")

    def free_state(self, state: ctypes.c_void_p) -> None:
        self._fn["fmi3FreeFMUState"](self._comp, ctypes.byref(state))


class Binding3:
    """A batched get/set between an FMI 3.0 instance and a float64 buffer: per FMI type one call
    over whole variables (arrays included); elements not in the binding keep their last value.
    Whole Float64 variables on consecutive slots are passed as a pointer into the buffer (no copy);
    the buffer must outlive the binding, as for :meth:`FmuInstance.bind`."""

    def __init__(self, fmu: Fmu3Instance, names: list[str], buffer: np.ndarray, offset: int):
        self.view = buffer[offset:offset + len(names)]
        self.comp = fmu._comp
        groups: dict[str, dict[int, list]] = {}  # call type -> vr -> [(slot, element)]
        for slot, n in enumerate(names):
            v = fmu.info.variables[n]
            if v.type not in ("Real", "Integer", "Enumeration", "Boolean"):
                raise CosimError(f"{fmu.name}.{n}: {v.fmi_type} variables cannot be connected")
            groups.setdefault(_CALL[v.fmi_type], {}).setdefault(v.vr, [v.size, n]).append((slot, v.element or 0))
        self.groups = []
        for t, by_vr in groups.items():
            vrs = list(by_vr)
            sizes = [by_vr[r][0] for r in vrs]
            starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int)
            slots = np.array([s for r in vrs for s, _ in by_vr[r][2:]], dtype=int)
            flat = np.array([starts[k] + e for k, r in enumerate(vrs) for _, e in by_vr[r][2:]], dtype=int)
            total = int(sum(sizes))
            # whole Float64 variables on consecutive slots: the FMU reads and writes the buffer itself
            direct = t == "Float64" and len(slots) == total and np.array_equal(flat, np.arange(total)) and \
                np.array_equal(slots, np.arange(slots[0], slots[0] + total))
            if direct:
                values = (ctypes.c_double * total).from_address(self.view.ctypes.data + 8 * int(slots[0]))
            else:
                values = (_CTYPES[t] * total)()
                self._prime(fmu, t, values, [by_vr[r][1] for r in vrs])
            arr = np.ctypeslib.as_array(values) if t != "Boolean" else None
            vr_arr = (ctypes.c_uint * len(vrs))(*vrs)
            self.groups.append((t, slots, flat, vr_arr, ctypes.c_size_t(len(vrs)), values, arr,
                                ctypes.c_size_t(total), fmu._fn[f"Set{t}"], fmu._fn[f"Get{t}"], direct))

    @staticmethod
    def _prime(fmu: Fmu3Instance, t: str, values, names: list[str]) -> None:
        """Start every whole array (one per value reference, ``names`` one of its variables each) from
        its values as last set, else its start values: elements the binding does not own are sent as
        they are."""
        k = 0
        for name in names:
            v = fmu.info.variables[name]
            elements = [name] if v.element is None else fmu.info.arrays[name[:name.rindex("[")]]
            last = fmu._arrays.get(v.vr)
            for j, e in enumerate(elements):
                s = fmu.info.variables[e].start if last is None else last[j]
                values[k] = (bool(s) if t == "Boolean" else s) if s is not None else 0
                k += 1

    def set(self) -> int:
        status = 0
        for t, slots, flat, vrs, nvr, values, arr, total, f_set, _, direct in self.groups:
            if direct:
                status = max(status, f_set(self.comp, vrs, nvr, values, total))
                continue
            v = self.view[slots]
            if t == "Boolean":
                for k, x in zip(flat, v):
                    values[k] = bool(x != 0.0)
            else:
                arr[flat] = v if t.startswith("Float") else np.rint(v)
            status = max(status, f_set(self.comp, vrs, nvr, values, total))
        return status

    def get(self) -> int:
        status = 0
        for t, slots, flat, vrs, nvr, values, arr, total, _, f_get, direct in self.groups:
            status = max(status, f_get(self.comp, vrs, nvr, values, total))
            if direct:
                continue
            if t == "Boolean":
                self.view[slots] = [1.0 if values[k] else 0.0 for k in flat]
            else:
                self.view[slots] = arr[flat]
        return status
