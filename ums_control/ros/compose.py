"""The three nodes composed in one process on one executor (docs/design.md §7).

``python -m ums_control.ros.compose --ros-args --params-file SCENARIO.yaml`` runs a
whole system (plant, observer for the FJM, controller) in one process, each node
reading its own section of the parameter file (:func:`compose_main`, through the shared
:func:`~.runner.run_node`). :func:`compose` builds the nodes for any caller (the
benchmark's composed mode, tests). This module imports the nodes; the nodes and their
base (:mod:`.runner`) do not import it.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any, cast

from rclpy.node import Node

from ..systems import system_for
from .controller_node import ControllerNode
from .observer_node import ObserverNode
from .plant_node import PlantNode
from .runner import run_node, wants_help

__all__ = ["compose", "compose_main"]


def compose(**kwargs: Any) -> list[Node]:
    """Plant, observer (FJM) and controller nodes in one process (docs/design.md §7).

    The plant is built first; its ``model`` decides whether an observer exists.
    ``kwargs`` go to every node (``context``, ``cli_args``, ...).
    """
    nodes: list[Node] = []
    try:
        plant = PlantNode(**kwargs)
        nodes.append(plant)
        if system_for(plant.model).has_observer:
            nodes.append(ObserverNode(**kwargs))
        nodes.append(ControllerNode(**kwargs))
    except BaseException:
        for n in nodes:
            cast(Any, n).destroy_node()
        raise
    return nodes


def compose_main(args: Sequence[str] | None = None) -> int:
    """``python -m ums_control.ros.compose``: a whole system composed in one process."""
    argv = list(sys.argv if args is None else args)
    if wants_help(argv):
        print("usage: python -m ums_control.ros.compose --ros-args --params-file SCENARIO.yaml")
        print("\nRuns plant, observer (FJM) and controller in one process on one executor;")
        print("each node reads its own section of the parameter file.")
        return 0
    return run_node(compose, argv, prog="ums_control.ros.compose")


if __name__ == "__main__":
    sys.exit(compose_main())
