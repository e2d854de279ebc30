"""Install the class-(1) plug-in of ``test/support/plugin_package`` without pip.

:func:`install_plugin` writes what ``pip install`` leaves in site-packages for it — a
``*.dist-info`` directory with ``METADATA`` and ``entry_points.txt`` — into a directory
of its own, and returns the ``PYTHONPATH`` entries that make it an installed
distribution: ``importlib.metadata`` finds its entry point ``twomass_code`` under
``ums_control.systems`` in this process (after :func:`activate`) and in every child
process given that ``PYTHONPATH`` (the nodes of ``ums-control run``).
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from pathlib import Path

from _repo import REPO, SUPPORT

PACKAGE = SUPPORT / "plugin_package"
"""The plug-in's source: ``ums_twomass_code.py``, ``pyproject.toml``, its scenario file."""
SCENARIO = PACKAGE / "twomass_code.yaml"
"""A parameter file naming the plug-in (``model: twomass_code``)."""
NAME = "twomass_code"
"""The plug-in's ``model`` name (its entry point's name)."""


def install_plugin(site: Path) -> list[str]:
    """Write the plug-in's distribution metadata under ``site``; its PYTHONPATH entries."""
    info = site / "ums_twomass_code-0.1.0.dist-info"
    info.mkdir(parents=True, exist_ok=True)
    (info / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: ums-twomass-code\nVersion: 0.1.0\n", encoding="utf-8"
    )
    (info / "entry_points.txt").write_text(
        f"[ums_control.systems]\n{NAME} = ums_twomass_code:system\n", encoding="utf-8"
    )
    return [str(site), str(PACKAGE)]


def child_env(paths: list[str]) -> dict[str, str]:
    """The environment of a child process that sees the plug-in (and this worktree's code)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([*paths, str(REPO), env.get("PYTHONPATH", "")])
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return env


def activate(paths: list[str]) -> None:
    """Put ``paths`` on this process's ``sys.path`` (undo: :func:`deactivate`)."""
    for p in reversed(paths):
        if p not in sys.path:
            sys.path.insert(0, p)


def deactivate(paths: list[str]) -> None:
    """Take ``paths`` off ``sys.path`` and forget the plug-in's module."""
    for p in paths:
        while p in sys.path:
            sys.path.remove(p)
    sys.modules.pop("ums_twomass_code", None)


@contextlib.contextmanager
def installed(site: Path) -> Iterator[list[str]]:
    """The plug-in installed under ``site`` and visible to this process's registry.

    On exit the registry forgets it (and rescans entry points at the next miss).
    """
    from ums_control.systems import SYSTEMS, registry

    paths = install_plugin(site)
    activate(paths)
    registry._loaded_entry_points = False
    try:
        yield paths
    finally:
        deactivate(paths)
        SYSTEMS.pop(NAME, None)
        registry._loaded_entry_points = False
