"""Observer and controller in one process, the estimate handed over by a function call.

``python -m ums_control.ros.fuse --ros-args --params-file SCENARIO.yaml`` runs the FJM's
(or a class-(1) system's) observer and controller in one process on one executor
(``ums-control run --fuse``; issue 25): the observer calls the controller's
:meth:`~.controller_node.ControllerNode.take_estimate` with each estimate message, so
the controller's command goes out before the estimate is published at all, and the
estimate is still published on ``joint_states/estimate`` for the recorder and tools.
The controller does not subscribe that topic. The lock-step critical path is then two
hops (plant → observer+controller → plant) instead of three; the numbers are the same
bit for bit (the same message objects, the same code: ``test/ros/test_run_fuse.py``).
Each node reads its own section of the parameter file and keeps its own name,
parameters, ``/diagnostics`` and lifecycle.

:func:`fuse_estimate` wires two nodes built elsewhere (:func:`.compose.compose` with
``fuse=True``, all three nodes in one process). Under ``$UMS_LOOP_PROFILE`` the handed-over
call is timed as the controller's ``joint_states/estimate`` callback
(:mod:`.loop_profile`), nested in the observer's and left out of its time. This module
imports the nodes; they do not import it.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any, cast

from rclpy.node import Node

from ..interface import TOPIC_ESTIMATE
from . import loop_profile
from .controller_node import ControllerNode
from .observer_node import ObserverNode
from .runner import run_node, wants_help

__all__ = ["fuse", "fuse_estimate", "fuse_main"]


def fuse_estimate(observer: ObserverNode, controller: ControllerNode) -> None:
    """The observer hands every estimate to ``controller`` (built ``estimate_by_call``)."""
    take: Any = controller.take_estimate
    prof = loop_profile.PROFILE
    if prof is not None:
        take = prof.callback(controller.get_name(), TOPIC_ESTIMATE, take)
        if controller.get_name() not in prof.nodes:
            prof.nodes.append(controller.get_name())
    observer.hand_estimate = take


def fuse(**kwargs: Any) -> list[Node]:
    """Observer and controller (estimate by call) in one process; ``kwargs`` go to both."""
    nodes: list[Node] = []
    try:
        observer = ObserverNode(**kwargs)
        nodes.append(observer)
        controller = ControllerNode(estimate_by_call=True, **kwargs)
        nodes.append(controller)
    except BaseException:
        for n in nodes:
            cast(Any, n).destroy_node()
        raise
    fuse_estimate(observer, controller)
    return nodes


def fuse_main(args: Sequence[str] | None = None) -> int:
    """``python -m ums_control.ros.fuse``: observer and controller fused in one process."""
    argv = list(sys.argv if args is None else args)
    if wants_help(argv):
        print("usage: python -m ums_control.ros.fuse --ros-args --params-file SCENARIO.yaml")
        print("\nRuns observer and controller in one process on one executor, the estimate")
        print("handed to the controller by a function call (and still published); each")
        print("node reads its own section of the parameter file.")
        return 0
    return run_node(fuse, argv, prog="ums_control.ros.fuse")


if __name__ == "__main__":
    sys.exit(fuse_main())
