"""What every live FMU instance shares, whatever its FMI version: messages, failures, state calls.

:class:`FmuInstance` is the interface the execution drives (:mod:`cosim.execution.system`);
:class:`cosim.fmi.instance2.Fmu2Instance` and :class:`cosim.fmi.instance3.Fmu3Instance` implement it
over fmpy for FMI 2.0 and 3.0, and :func:`cosim.fmi.open_instance` picks one for an FMU.  The hot
loop calls the FMU's own ctypes functions with arrays built once (:meth:`FmuInstance.bind`), never
fmpy's list-converting helpers.
"""
from __future__ import annotations

import ctypes
import re

import numpy as np

from cosim.errors import CosimError
from cosim.fmi.model import FmuInfo

# live instances by instance name: pythonfmu calls the logger of the instance created last for every
# instance of the process, and passes the sending instance's name, so messages are routed by it
_LIVE: dict[str, "FmuInstance"] = {}
_ABANDONED: list["FmuInstance"] = []  # instances left after a failed initialisation (see abandon)


def load_slave(slave_class, info: FmuInfo, directory: str, name: str):
    """fmpy's slave of ``info`` unzipped in ``directory``: its shared library loaded, or one line naming
    the FMU when the library cannot be (not a library, a missing symbol or dependency)."""
    try:
        return slave_class(guid=info.guid, unzipDirectory=directory, modelIdentifier=info.identifier,
                           instanceName=name)
    except Exception as e:  # noqa: BLE001 - whatever fmpy meets loading the FMU's library is the FMU's
        why = " ".join(str(e).replace(directory, "").split())
        raise CosimError(f"{info.path}: its shared library cannot be loaded ({why[:300]})") from None


def register_live(fmu: "FmuInstance") -> None:
    _LIVE[fmu.name] = fmu


class FmuInstance:
    """A live co-simulation instance of an FMU: the calls the execution makes, in either FMI version."""

    STATE_CALLS: tuple[str, str, str] = ("", "", "")  # the version's get, set and free FMU state calls

    def __init__(self, name: str, info: FmuInfo):
        self.name = name
        self.info = info
        self.messages: list[str] = []
        self._slave = None  # fmpy's FMU2Slave / FMU3Slave once instantiated
        self._fn: dict = {}  # the FMU's own ctypes functions by FMI name
        self._comp = None  # the instance pointer for them

    # -- the version's calls (each subclass) ------------------------------------
    def instantiate(self) -> None:
        raise NotImplementedError

    def setup(self, start: float, stop: float) -> None:
        raise NotImplementedError

    def enter_initialization(self) -> None:
        raise NotImplementedError

    def exit_initialization(self) -> None:
        raise NotImplementedError

    def terminate(self) -> None:
        raise NotImplementedError

    def terminated_at(self) -> float | None:
        """After a discarded doStep: the FMU's last successful time if it has terminated, else None."""
        raise NotImplementedError

    def set_parameter(self, name: str, value) -> None:
        raise NotImplementedError

    def get(self, name: str):
        raise NotImplementedError

    def bind(self, names: list[str], buffer: np.ndarray, offset: int):
        """Pre-built binding for a batched get/set of ``names`` into ``buffer[offset:offset+len(names)]``
        (a float64 array that must outlive the binding), for the functions :meth:`raw` returns."""
        raise NotImplementedError

    def raw(self):
        """(component, set, get, doStep) for the hot loop, each taking a binding of :meth:`bind`."""
        raise NotImplementedError

    CALL_NAMES: dict[str, str] = {}  # the execution's name of a hot-loop call (set, get, doStep) → the FMI function

    @classmethod
    def call_name(cls, generic: str) -> str:
        """The FMI function a failure of the execution's call ``generic`` names."""
        return cls.CALL_NAMES.get(generic, generic)

    # -- messages and failures ----------------------------------------------------
    def last_message(self) -> str:
        """The FMU's last message, its last line (a Python FMU's exception as its text)."""
        for m in reversed(self.messages):
            line = m.strip().splitlines()[-1] if m.strip() else ""
            if line:
                exc = re.fullmatch(r"[A-Za-z_]*(?:Error|Exception)\((['\"])(.*)\1\)", line)
                return exc.group(2) if exc else line
        return "no message from the FMU"

    def _call(self, what: str, fn):
        try:
            return fn()
        except Exception as e:  # noqa: BLE001 - FMU failures become one readable line
            if self.messages:
                raise CosimError(f"{self.name}: {self.last_message()} (the FMU refused {what})") from None
            raise CosimError(f"{self.name}: {what} failed without a message from the FMU ({e})") from None

    def abandon(self) -> None:
        """Leave an instance whose initialisation failed without another call into it.  FMI 2.0
        allows only fmi2FreeInstance there, and pythonfmu 0.7 crashes (SIGSEGV) on that call
        after one of its instances raised during initialisation, when the extraction folder is
        reused; the instance is left to the process (a few kB), its logger kept alive."""
        self._unregister()
        if self._slave is not None:
            _ABANDONED.append(self)
            self._slave = None

    def _unregister(self) -> None:
        if _LIVE.get(self.name) is self:
            del _LIVE[self.name]

    # -- state -----------------------------------------------------------------
    def get_state(self) -> ctypes.c_void_p:
        state, name = ctypes.c_void_p(), self.STATE_CALLS[0]
        if self._fn[name](self._comp, ctypes.byref(state)) > 1:
            raise CosimError(f"{self.name}: {name} failed: {self.last_message()}")
        return state

    def set_state(self, state: ctypes.c_void_p) -> None:
        name = self.STATE_CALLS[1]
        if self._fn[name](self._comp, state) > 1:
            raise CosimError(f"{self.name}: {name} failed: {self.last_message()}")

    def free_state(self, state: ctypes.c_void_p) -> None:
        self._fn[self.STATE_CALLS[2]](self._comp, ctypes.byref(state))
