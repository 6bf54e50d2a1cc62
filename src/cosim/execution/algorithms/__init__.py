"""Co-simulation algorithms: how the bound FMUs get from one communication point to the next.

An algorithm is a class with the traits below and four methods (:class:`Algorithm`).  The
:class:`cosim.execution.Execution` owns the time grid, the stop flag, the checks and the observers,
and calls

* ``setup(system, grid)`` once, with the :class:`cosim.execution.system.BoundSystem` and the
  :class:`cosim.execution.grid.TimeGrid`;
* ``initialise()`` for a consistent start point (returns the Newton iterations spent on loops);
* ``step(n, t, h)`` for each step: from t to the next point, leaving the system evaluated there;
  returns whether the step was accepted;
* ``finish(stats)`` to add what it knows to the run's :class:`cosim.execution.RunStats`.

``observers()`` may return observers of its own (the explicit loop's coupling energy monitor).
Adding an algorithm is one module with such a class and one :func:`register` call (below for the
built-in ones); ``cosim run --algorithm NAME`` and the orchestration's ``algorithm`` then take it.
An installed package offers one to the command line by an entry point in the group
``cosim.algorithms`` (``NAME = "package.module:Class"``), loaded the first time a name is looked up.
"""
from __future__ import annotations

from cosim.errors import CosimError, shown
from cosim.execution.algorithms.base import Algorithm

__all__ = ["Algorithm", "get", "names", "register"]

_REGISTRY: dict[str, type[Algorithm]] = {}
_PLUGINS = "cosim.algorithms"  # the entry-point group of algorithms from other packages
_plugins_loaded = False


def register(cls: type[Algorithm]) -> type[Algorithm]:
    """Make ``cls`` available under ``cls.name`` (usable as a class decorator)."""
    _REGISTRY[cls.name] = cls
    return cls


def names() -> list[str]:
    """Every algorithm's name, the built-in ones first."""
    _load_plugins()
    return list(_REGISTRY)


def get(name: str, where: str = "algorithm") -> type[Algorithm]:
    """The algorithm registered as ``name``; ``where`` names the option in the error."""
    if name not in _REGISTRY:
        _load_plugins()
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise CosimError(f"{where} {shown(name)}: expected one of {', '.join(_REGISTRY)}") from None


def _load_plugins() -> None:
    """Register the algorithms installed packages offer (entry points in ``cosim.algorithms``)."""
    global _plugins_loaded
    if _plugins_loaded:
        return
    _plugins_loaded = True
    from importlib.metadata import entry_points

    for ep in entry_points(group=_PLUGINS):
        try:
            cls = ep.load()
        except Exception as e:  # noqa: BLE001 - another package's failure is named, not a traceback
            raise CosimError(f"algorithm {ep.name!r} ({ep.value}, entry point in {_PLUGINS}): it does not "
                             f"import: {type(e).__name__}: {e}") from None
        if not (isinstance(cls, type) and issubclass(cls, Algorithm)) or getattr(cls, "name", None) != ep.name:
            raise CosimError(f"algorithm {ep.name!r} ({ep.value}, entry point in {_PLUGINS}): expected a "
                             f"subclass of cosim.execution.algorithms.Algorithm named {ep.name!r}")
        register(cls)


def _builtin() -> None:
    from cosim.execution.algorithms import explicit, implicit

    for cls in (explicit.Auto, explicit.Jacobi, explicit.GaussSeidel, implicit.Implicit):
        register(cls)


_builtin()
