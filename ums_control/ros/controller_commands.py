"""The controller node's reference commands: ``controller/setpoint``,
``controller/joint_trajectory`` and the vessel's ``controller/path`` (docs/design.md §1.4).

The message handlers and the per-sample evaluation of the commanded reference, moved verbatim
from ``ros/controller_node.py`` (one concept per module); the queues and the reference they
command are :class:`~.reference_inbox.ReferenceInbox` and :class:`~.reference_inbox.PathInbox`.
An unstamped command's apply time is logged at INFO (the determinism rule of docs/design.md §1.4).
"""

from __future__ import annotations

from typing import Any

from nav_msgs.msg import Path as NavPath
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from ..interface import (
    TOPIC_JOINT_TRAJECTORY,
    TOPIC_PATH,
    TOPIC_SETPOINT,
    MessageRejected,
    StampTracker,
    decode_joint_trajectory,
    decode_setpoint,
)
from .managed import UmsLifecycleNode
from .reference_inbox import PathInbox, ReferenceInbox, decode_path

__all__ = ["ReferenceCommands"]


class ReferenceCommands(UmsLifecycleNode):
    """The reference-command part of :class:`~.controller_node.ControllerNode` (module doc).

    The node sets the attributes below in ``on_configured``.
    """

    stamps: StampTracker
    joint_names: tuple[str, str]
    _inbox: ReferenceInbox
    _paths: PathInbox

    def _on_setpoint(self, msg: Float64MultiArray) -> None:
        """A setpoint [rad]: the filter's target from the next sample on."""
        try:
            reason = self._inbox.offer_setpoint(decode_setpoint(msg))
        except MessageRejected as exc:
            reason = exc.reason
        self._took(TOPIC_SETPOINT, reason)

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        """A trajectory of the unactuated joint, for the time of its stamp (0: now)."""
        try:
            reason = self._inbox.offer_trajectory(
                *decode_joint_trajectory(msg, self.joint_names[1])
            )
        except MessageRejected as exc:
            reason = exc.reason
        self._took(TOPIC_JOINT_TRAJECTORY, reason)

    def _on_path(self, msg: NavPath) -> None:
        """The vessel's waypoints, for the time of the stamp (0: now)."""
        try:
            reason = self._paths.offer(*decode_path(msg))
        except MessageRejected as exc:
            reason = exc.reason
        self._took(TOPIC_PATH, reason)

    def _took(self, topic: str, reason: str | None) -> None:
        if reason is None:
            self.health.count("reference_commands")
        else:
            self.reject(topic, reason)

    def _reference_at(self, t: float, stamp_ns: int, x3: float) -> Any:
        """x3d and its derivatives at sample time ``t`` (None: the paper's reference)."""
        origin = self.stamps.origin_ns
        seen = len(self._inbox.applied)
        out, refusals = self._inbox.at(t, stamp_ns if origin is None else origin, x3)
        for _, when, value in self._inbox.applied[seen:]:
            what = f"setpoint {value:g}" if value is not None else "unstamped trajectory"
            self.get_logger().info(f"{what} applied from t = {when:.9g} s")
        for reason in refusals:
            self.health.count("refused_commands")
            self.get_logger().warning(reason)
        return out
