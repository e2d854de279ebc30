"""A lock-step run that receives one reference message a user publishes on a topic.

The lock-step tests of the commanded references (a trajectory, a vessel's path) publish
their message from this process, stamped :data:`LEAD` after the simulated time at which
they send it: a fixed stamp came too late on fast idle machines (sent at 1.245 s for a
stamp of 1.2 s, at 1.791 s for 1.0 s: the nodes discover this process's publisher 1-2 s
after the loop starts). The test then writes the offline reference file with that stamp.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from _inprocess import ros_context

LEAD = 0.5
"""The message's stamp [s] is this long after the simulated time of sending (on the 1 ms
grid, rounded up)."""


WALL_TIMEOUT = 600.0
"""The run's wall-time limit [s]: a 3.8 s lock-step run took more than the default 120 s at a
load average of 22 on 2 cores (the class-(1) case, 2026-12-24)."""


def run_receiving(
    scenario: Path,
    bag: Path,
    work: Path,
    duration: float,
    topic: str,
    msg_type: type,
    message: Callable[[float], Any],
) -> tuple[Any, float]:
    """``run_system(scenario, lockstep, duration)`` while this process publishes
    ``message(stamp)`` once on ``topic``, when the controller and the recorder have matched.

    Returns the run's result and the stamp [s] of the message sent; asserts it was sent.
    """
    import rclpy

    from ums_control.system.launcher import run_system

    sent: dict[str, float] = {}
    result: dict[str, Any] = {}
    with ros_context() as ctx:
        node = rclpy.create_node("user", context=ctx)
        pub = node.create_publisher(msg_type, topic, 10)

        def on_poll(info: dict[str, Any]) -> None:  # the launcher's 50 ms poll
            if "at" in sent or pub.get_subscription_count() < 2:  # controller, recorder
                return
            sent["at"] = float(info.get("sim_time") or 0.0)
            sent["stamp"] = math.ceil((sent["at"] + LEAD) * 1000.0) / 1000.0
            pub.publish(message(sent["stamp"]))

        worker = threading.Thread(
            target=lambda: result.update(
                res=run_system(
                    str(scenario), mode="lockstep", duration=duration, bag=bag,
                    progress=False, verbose=False, work_parent=work, on_poll=on_poll,
                    wall_timeout=WALL_TIMEOUT,
                )
            )
        )  # fmt: skip
        worker.start()
        worker.join(timeout=WALL_TIMEOUT + 60)
    res = result["res"]
    assert res.exit_code == 0, res.message
    assert "stamp" in sent, "the message was never sent"
    return res, sent["stamp"]
