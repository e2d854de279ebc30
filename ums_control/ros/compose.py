"""The three nodes composed in one process on one executor (docs/design.md §7).

``python -m ums_control.ros.compose [--fuse] --ros-args --params-file SCENARIO.yaml`` runs a
whole system (plant, observer for the FJM, controller) in one process, each node
reading its own section of the parameter file (:func:`compose_main`, through the shared
:func:`~.runner.run_node`). With ``--fuse`` (``run --compose --fuse``) the observer hands
each estimate to the controller by a function call (:mod:`.fuse`), still publishing it.
:func:`compose` builds the nodes for any caller (the benchmark's composed mode, tests).
This module imports the nodes; the nodes and their base (:mod:`.runner`) do not import it.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any, cast

from rclpy.node import Node

from ..system.roles import FUSE_ARGUMENT  # the launcher's, declared once
from ..systems import system_for
from .controller_node import ControllerNode
from .fuse import fuse_estimate
from .observer_node import ObserverNode
from .plant_node import PlantNode
from .runner import run_node, wants_help

__all__ = ["FUSE_ARGUMENT", "compose", "compose_main"]


def compose(*, fuse: bool = False, **kwargs: Any) -> list[Node]:
    """Plant, observer (FJM) and controller nodes in one process (docs/design.md §7).

    The plant is built first; its ``model`` decides whether an observer exists.
    ``kwargs`` go to every node (``context``, ``cli_args``, ...). ``fuse``: the observer
    hands each estimate to the controller by a call (:func:`.fuse.fuse_estimate`).
    """
    nodes: list[Node] = []
    try:
        plant = PlantNode(**kwargs)
        nodes.append(plant)
        observer = None
        if system_for(plant.model).has_observer:
            observer = ObserverNode(**kwargs)
            nodes.append(observer)
        by_call = fuse and observer is not None
        controller = ControllerNode(estimate_by_call=by_call, **kwargs)
        nodes.append(controller)
    except BaseException:
        for n in nodes:
            cast(Any, n).destroy_node()
        raise
    if by_call and observer is not None:
        fuse_estimate(observer, controller)
    # the process stops as the plant is done, before the controller could take plant/done:
    # told directly, it sends no stop zero command (the bag as the separate processes')
    plant.done_hooks.append(controller.run_done_at)
    return nodes


def _non_ros(argv: Sequence[str]) -> list[str]:
    """The arguments before ``--ros-args`` (the program name left out)."""
    out = []
    for a in list(argv)[1:]:
        if a == "--ros-args":
            break
        out.append(a)
    return out


def compose_main(args: Sequence[str] | None = None) -> int:
    """``python -m ums_control.ros.compose``: a whole system composed in one process."""
    argv = list(sys.argv if args is None else args)
    if wants_help(argv):
        print(
            "usage: python -m ums_control.ros.compose [--fuse] --ros-args --params-file "
            "SCENARIO.yaml"
        )
        print("\nRuns plant, observer (FJM) and controller in one process on one executor;")
        print("each node reads its own section of the parameter file. --fuse: the observer")
        print("hands each estimate to the controller by a function call (still published).")
        return 0
    fused = FUSE_ARGUMENT in _non_ros(argv)
    return run_node(lambda: compose(fuse=fused), argv, prog="ums_control.ros.compose")


if __name__ == "__main__":
    sys.exit(compose_main())
