"""The protocol every co-simulation algorithm implements (see :mod:`cosim.execution.algorithms`)."""
from __future__ import annotations

from typing import ClassVar


class Algorithm:
    """The protocol every algorithm implements (a base class only for its traits and defaults)."""

    name: ClassVar[str]
    summary: ClassVar[str] = ""  # one line for --help and the run summary
    gauss_seidel: ClassVar[bool] = False  # the plan steps instances in dependency order with fresh values
    impedance: ClassVar[bool] = False  # default of algorithm.impedance (bodies integrate their coupling)
    energy_monitor: ClassVar[bool] = False  # it runs the coupling energy monitor (explicit coupling does)
    sets_every_input: ClassVar[bool] = False  # each step sets every driven input, not only changing ones
    rolls_back: ClassVar[bool] = False  # needs FMU state save and restore
    adaptive: ClassVar[bool] = False  # estimates each step's error: runs by tolerance (below)

    def __init__(self, orch):
        self.orch = orch

    def setup(self, system, grid) -> None:
        raise NotImplementedError

    def initialise(self) -> int:
        raise NotImplementedError

    def step(self, n: int, t: float, h: float) -> bool:
        raise NotImplementedError

    def finish(self, stats) -> None:
        pass

    def observers(self) -> list:
        return []

    # -- runs by tolerance (adaptive = True; cosim.execution.stepcontrol) -----------------------
    error_order: int = 1  # the power of h the step error scales with

    def try_step(self, t: float, h: float, breakpoint: bool) -> float:
        """Take the step t → t + h (``breakpoint``: it ends on a known discontinuity of an external input)
        and return its estimated error over the tolerance (≤ 1: within; NaN or inf: non-finite)."""
        raise NotImplementedError

    def worst(self) -> str:
        """The input with the largest error of the last step."""
        return ""

    def accept(self, t: float, breakpoint: bool) -> None:
        """The step just taken ends at the accepted point ``t`` [s]."""

    def save(self):
        """Everything a rejected step must restore (the FMUs' states, the master's buffers)."""
        raise NotImplementedError

    def restore(self, saved) -> None:
        raise NotImplementedError

    def discard(self, saved) -> None:
        """Free what :meth:`save` took."""

