"""The registry of systems: ``SYSTEMS`` (name → description) and :func:`system_for`.

Like rosbags' ``STORAGE_PLUGINS``: the shipped systems are registered here; an
installed package adds one under the entry-point group :data:`ENTRY_POINT_GROUP`
(``ums_control.systems``), whose object is a :class:`SystemDescription` or a
callable returning one. Entry points are loaded lazily, the first time a name is not
found among the registered ones (or :func:`registered` lists them); a plug-in that
fails to load, or that loads something else, is one line naming the entry point.
"""

from __future__ import annotations

import importlib.metadata
from collections.abc import Mapping
from typing import Any

from .base import ConfigError, SystemDescription
from .class1 import CLASS1
from .fjm import FJM
from .usv import USV

__all__ = ["ENTRY_POINT_GROUP", "SYSTEMS", "metrics_for", "register", "registered", "system_for"]

ENTRY_POINT_GROUP = "ums_control.systems"
"""The entry-point group an installed package registers its systems under."""

SYSTEMS: dict[str, SystemDescription] = {FJM.name: FJM, USV.name: USV, CLASS1.name: CLASS1}
"""Registered systems by their ``model`` name (the shipped ones, then plug-ins)."""

_loaded_entry_points = False


def register(system: SystemDescription, *, replace: bool = False) -> SystemDescription:
    """Add ``system`` to :data:`SYSTEMS` under its name.

    Raises
    ------
    ConfigError
        A system of that name is registered already (unless ``replace``).
    """
    if not isinstance(system, SystemDescription):
        raise ConfigError(f"a system must be a SystemDescription, not {type(system).__name__}")
    if system.name in SYSTEMS and not replace and SYSTEMS[system.name] is not system:
        raise ConfigError(f"system {system.name!r} is registered already")
    SYSTEMS[system.name] = system
    return system


def _load_entry_points() -> None:
    global _loaded_entry_points
    if _loaded_entry_points:
        return
    _loaded_entry_points = True
    for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in SYSTEMS:
            continue
        where = f"entry point {ep.name} = {ep.value} ({ENTRY_POINT_GROUP})"
        try:
            obj: Any = ep.load()
            system = obj() if callable(obj) and not isinstance(obj, SystemDescription) else obj
        except Exception as exc:  # a plug-in's failure: one line, never a traceback
            raise ConfigError(f"{where}: cannot load: {exc}") from None
        if not isinstance(system, SystemDescription):
            raise ConfigError(f"{where}: is not a SystemDescription")
        if system.name != ep.name:
            raise ConfigError(f"{where}: describes system {system.name!r}, not {ep.name!r}")
        SYSTEMS[ep.name] = system


def registered() -> tuple[str, ...]:
    """Names of every registered system, plug-ins included (shipped first, in order)."""
    _load_entry_points()
    return tuple(SYSTEMS)


def system_for(model: Any) -> SystemDescription:
    """The description of the system named ``model``.

    Raises
    ------
    ConfigError
        No system of that name: one line listing the registered ones.
    """
    if isinstance(model, str) and model in SYSTEMS:
        return SYSTEMS[model]
    _load_entry_points()
    if isinstance(model, str) and model in SYSTEMS:
        return SYSTEMS[model]
    raise ConfigError(f"unknown model {model!r}; registered systems: {', '.join(registered())}")


def metrics_for(model: str, signals: Mapping[str, Any], meta: Mapping[str, Any]) -> dict[str, Any]:
    """Metrics of a run (docs/design.md §4 of the paper's two systems) given its model and meta."""
    return system_for(model).metrics(signals, meta)
