"""One live FMI 2.0 co-simulation instance over fmpy: parameters, fast batched get/set, state.

Every connectable value lives in the execution's float64 buffer: Integer, Enumeration and Boolean
variables (0.0 / 1.0) are converted on their way in and out (:class:`MixedBinding`), so an FMU from
any tool joins the same loop; String variables are parameters only.
"""
from __future__ import annotations

import ctypes
import math

import numpy as np
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, defaultCallbacks

from cosim.errors import CosimError
from cosim.fmi.extract import extracted
from cosim.fmi.instance import _LIVE, FmuInstance, load_slave


class Fmu2Instance(FmuInstance):
    """A live instance of an FMU (co-simulation, FMI 2.0)."""

    STATE_CALLS = ("fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate")
    CALL_NAMES = {"set": "fmi2SetReal", "get": "fmi2GetReal", "doStep": "fmi2DoStep"}

    # -- lifecycle -----------------------------------------------------------
    def instantiate(self) -> None:
        info = self.info
        info.check_binary()
        self._slave = load_slave(FMU2Slave, info, str(extracted(info.path)), self.name)
        self._callbacks = fmi2CallbackFunctions()
        self._logger = fmi2CallbackLoggerTYPE(self._log)  # logging on, or Python errors vanish
        self._callbacks.logger = self._logger
        self._callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self._callbacks.freeMemory = defaultCallbacks.freeMemory
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(ctypes.byref(self._callbacks))
        except Exception:  # noqa: BLE001 - formatting proxy is optional
            pass
        _LIVE[self.name] = self
        self._call("instantiate", lambda: self._slave.instantiate(callbacks=self._callbacks, loggingOn=True))
        self.component = self._slave.component
        dll = self._slave.dll
        # fresh function pointers (CDLL item access does not share fmpy's wrapped ones)
        self._fn = {n: dll[n] for n in ("fmi2SetReal", "fmi2GetReal", "fmi2DoStep", "fmi2SetInteger",
                                        "fmi2GetInteger", "fmi2SetBoolean", "fmi2GetBoolean",
                                        "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate")}
        for f in self._fn.values():
            f.restype = ctypes.c_int
        self._fn["fmi2DoStep"].argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        self._comp = ctypes.c_void_p(self.component)

    def _log(self, env, instance, status, category, message):
        text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
        name = instance.decode("utf-8", "replace") if isinstance(instance, bytes) else str(instance or "")
        _LIVE.get(name, self).messages.append(text.strip())

    def setup(self, start: float, stop: float) -> None:
        self._call("setupExperiment", lambda: self._slave.setupExperiment(startTime=start, stopTime=stop))

    def enter_initialization(self) -> None:
        self._call("enterInitializationMode", self._slave.enterInitializationMode)

    def exit_initialization(self) -> None:
        self._call("exitInitializationMode", self._slave.exitInitializationMode)

    def terminate(self) -> None:
        """fmi2Terminate, then fmi2FreeInstance (the library stays loaded)."""
        self._unregister()
        if self._slave is not None:
            try:
                self._slave.terminate()
                # free the instance but keep the shared library loaded: unloading a library that
                # embeds Python (pythonfmu) while the interpreter lives corrupts the heap at exit
                self._slave.fmi2FreeInstance(self._slave.component)
            except Exception:  # noqa: BLE001 - best effort at shutdown
                pass
            self._slave = None

    def terminated_at(self) -> float | None:
        """After a discarded fmi2DoStep: the FMU's last successful time if it has terminated, else None."""
        try:
            done, t = ctypes.c_int(), ctypes.c_double()
            f_bool, f_real = self._slave.dll.fmi2GetBooleanStatus, self._slave.dll.fmi2GetRealStatus
            f_bool.restype = f_real.restype = ctypes.c_int
            if f_bool(self._comp, 3, ctypes.byref(done)) == 0 and done.value:  # fmi2Terminated
                return t.value if f_real(self._comp, 2, ctypes.byref(t)) == 0 else math.nan  # LastSuccessfulTime
        except Exception:  # noqa: BLE001 - an FMU without the status functions has not terminated
            pass
        return None

    # -- variables by name (set-up time, not the hot loop) -----------------------
    def set_parameter(self, name: str, value) -> None:
        v = self.info.variables[name]
        s = self._slave
        try:
            if v.type == "Real":
                s.setReal([v.vr], [float(value)])
            elif v.type in ("Integer", "Enumeration"):
                s.setInteger([v.vr], [int(value)])
            elif v.type == "Boolean":
                s.setBoolean([v.vr], [bool(value)])
            else:
                s.setString([v.vr], [str(value)])
        except Exception:  # noqa: BLE001
            raise CosimError(f"{self.name}.{name}: setting {value!r} failed: {self.last_message()}") from None

    def get(self, name: str):
        v = self.info.variables[name]
        s = self._slave
        if v.type == "Real":
            return s.getReal([v.vr])[0]
        if v.type in ("Integer", "Enumeration"):
            return s.getInteger([v.vr])[0]
        if v.type == "Boolean":
            return s.getBoolean([v.vr])[0]
        return s.getString([v.vr])[0].decode() if isinstance(s.getString([v.vr])[0], bytes) \
            else s.getString([v.vr])[0]

    # -- hot loop ------------------------------------------------------------
    def bind(self, names: list[str], buffer: np.ndarray, offset: int):
        """(vr array, count, value pointer) when all are Real, else a :class:`MixedBinding` in the
        first place; :meth:`raw` takes either."""
        types = {self.info.variables[x].type for x in names}
        if types <= {"Real"}:
            n = len(names)
            vrs = (ctypes.c_uint * n)(*[self.info.variables[x].vr for x in names])
            ptr = ctypes.cast(buffer.ctypes.data + 8 * offset, ctypes.POINTER(ctypes.c_double))
            return vrs, ctypes.c_size_t(n), ptr
        return MixedBinding(self, names, buffer, offset), len(names), None

    def raw(self):
        """(component, set, get, doStep) for the master's hot loop: the FMU's own fmi2SetReal and
        fmi2GetReal when every connectable variable is Real, else functions that also take a
        :class:`MixedBinding`."""
        f_set, f_get = self._fn["fmi2SetReal"], self._fn["fmi2GetReal"]
        if any(v.type != "Real" and v.type != "String" and v.causality in ("input", "output")
               for v in self.info.variables.values()):
            real_set, real_get = f_set, f_get

            def f_set(comp, a, n, p):
                return a.set() if type(a) is MixedBinding else real_set(comp, a, n, p)

            def f_get(comp, a, n, p):
                return a.get() if type(a) is MixedBinding else real_get(comp, a, n, p)
        return self._comp, f_set, f_get, self._fn["fmi2DoStep"]

class MixedBinding:
    """A batched get/set of variables of several types (Real, Integer, Enumeration, Boolean) between
    an FMU and a float64 buffer: one FMI call per type, values converted (Boolean: 0.0 / 1.0)."""

    _CALLS = {"Real": ("fmi2SetReal", "fmi2GetReal", ctypes.c_double),
              "Integer": ("fmi2SetInteger", "fmi2GetInteger", ctypes.c_int),
              "Enumeration": ("fmi2SetInteger", "fmi2GetInteger", ctypes.c_int),
              "Boolean": ("fmi2SetBoolean", "fmi2GetBoolean", ctypes.c_int)}

    def __init__(self, fmu: Fmu2Instance, names: list[str], buffer: np.ndarray, offset: int):
        self.view = buffer[offset:offset + len(names)]
        self.comp = fmu._comp
        groups: dict[str, list[int]] = {}
        for k, x in enumerate(names):
            t = fmu.info.variables[x].type
            if t == "String":
                raise CosimError(f"{fmu.name}.{x}: String variables can be parameters, not connected signals")
            groups.setdefault("Integer" if t == "Enumeration" else t, []).append(k)
        self.groups = []
        for t, idx in groups.items():
            f_set, f_get, ctype = self._CALLS[t]
            n = len(idx)
            vrs = (ctypes.c_uint * n)(*[fmu.info.variables[names[k]].vr for k in idx])
            values = (ctype * n)()
            self.groups.append((t == "Boolean", t == "Real", np.array(idx, dtype=int), vrs, ctypes.c_size_t(n),
                                values, np.ctypeslib.as_array(values), fmu._fn[f_set], fmu._fn[f_get]))

    def set(self) -> int:
        status = 0
        for boolean, real, idx, vrs, n, values, arr, f_set, _ in self.groups:
            v = self.view[idx]
            arr[:] = (v != 0.0) if boolean else (v if real else np.rint(v))
            status = max(status, f_set(self.comp, vrs, n, values))
        return status

    def get(self) -> int:
        status = 0
        for _, _, idx, vrs, n, values, arr, _, f_get in self.groups:
            status = max(status, f_get(self.comp, vrs, n, values))
            self.view[idx] = arr
        return status
