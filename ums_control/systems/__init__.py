"""Systems: one description per plant, looked up by name from a registry.

A system (the FJM, the USV, a plug-in) is the unit of the architecture: its
:class:`~ums_control.systems.base.SystemDescription` says what it has (state and
measured coordinates, node roles, parameter rows, scenario builder, topics, metrics,
figure labels), and every other layer asks :func:`system_for` instead of comparing
the model's name. Installed packages add systems under the entry-point group
``ums_control.systems`` (loaded lazily, see :mod:`ums_control.systems.registry`).

Imports: ``core``, ``interface``; never ``rclpy``, ``rosbags``, ``matplotlib``, ``yaml``.
"""

from . import registry
from .base import ConfigError, SystemDescription, TuningSpec
from .class1_plugin import class1_plugin
from .registry import ENTRY_POINT_GROUP, SYSTEMS, metrics_for, register, registered, system_for

__all__ = [
    "ENTRY_POINT_GROUP",
    "SYSTEMS",
    "ConfigError",
    "SystemDescription",
    "TuningSpec",
    "class1_plugin",
    "metrics_for",
    "register",
    "registered",
    "registry",
    "system_for",
]
