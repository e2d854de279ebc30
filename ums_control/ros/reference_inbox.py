"""The controller node's reference commands: messages in, the commanded reference out.

What :class:`~ums_control.ros.controller_node.ControllerNode` does with
``controller/setpoint`` and ``controller/joint_trajectory`` (docs/design.md §1.4), without
rclpy: a decoded message is queued with its stamp (nanoseconds, or None for "now"); at each
sample the queue is scheduled into the :class:`~ums_control.core.commanded.CommandedReference`
— the object the offline simulator steps — with each stamp turned into a time since the
controller's t0 as the input stamps are (``k * dt`` on the sample grid,
:meth:`~ums_control.interface.StampTracker.time_of`), so a lock-step run equals
``simulate --reference`` bit for bit. The vessel's ``controller/path`` likewise
(:class:`PathInbox`, :class:`~ums_control.core.usv_path.PathFollower`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Generic, TypeVar

from ..core.commanded import CommandedReference, SetpointCommand, TrajectoryCommand
from ..core.references import Derivatives
from ..core.trajectory import TrajectoryPoint
from ..core.usv import USVControlOutput
from ..core.usv_path import PathCommand, PathFollower, check_waypoints
from ..interface import NS_PER_S, MessageRejected, TrajectoryPointValues

__all__ = ["PathInbox", "ReferenceInbox", "decode_path"]

C = TypeVar("C")
"""What an inbox queues: a decoded command."""


class _Inbox(Generic[C]):
    """Queued commands of one kind, each with its stamp, and what they command.

    Parameters
    ----------
    scenario : object
        The controller's scenario; its settings of the inbox's kind (the subclass's
        :meth:`restart` reads them) choose the source; none, or ``paper``: nothing is
        commanded.
    dt : float
        Sample period [s].
    dt_ns : int
        Sample period [ns] (the grid of the stamps).
    """

    def __init__(self, scenario: object, dt: float, dt_ns: int) -> None:
        self.dt, self.dt_ns = dt, dt_ns
        self._queue: list[tuple[int | None, C]] = []
        """Each command with its stamp [ns] (None: from the next sample on)."""
        self.restart(scenario)

    def restart(self, scenario: object) -> None:
        """A fresh commanded object from ``scenario`` (at the start, and when the input
        stream restarted); the queue is kept."""
        raise NotImplementedError

    def time_of(self, stamp_ns: int, origin_ns: int) -> float:
        """A stamp as a time since t0 [s]: ``k * dt`` on the sample grid, else ns / 1e9."""
        k, rem = divmod(stamp_ns - origin_ns, self.dt_ns)
        return k * self.dt if rem == 0 else (stamp_ns - origin_ns) / NS_PER_S


class ReferenceInbox(_Inbox[TrajectoryCommand | SetpointCommand]):
    """Queued reference commands of one controller and the reference they command.

    Parameters as :class:`_Inbox`: the scenario's ``reference`` settings (an FJM
    scenario's) choose the source.
    """

    reference: CommandedReference | None

    def __init__(self, scenario: object, dt: float, dt_ns: int) -> None:
        super().__init__(scenario, dt, dt_ns)
        self.applied: list[tuple[str, float, float | None]] = []
        """Each unstamped command (a setpoint; a trajectory stamped 0) with the sample time
        [s] it was applied from, and a setpoint's value: (``setpoint``, t, value) or
        (``trajectory``, t, None). The node logs each (docs/design.md §1.4: the determinism
        rule); ``simulate --reference`` with that time reproduces the run."""

    @property
    def source(self) -> str:
        """``paper``, ``setpoint`` or ``trajectory``."""
        return "paper" if self.reference is None else self.reference.source

    def _refusal(self, kind: str) -> str | None:
        if self.source != kind:
            return f"a {kind}, but reference_source is {self.source!r}"
        return None

    def offer_setpoint(self, value: float) -> str | None:
        """Queue a setpoint [rad] for the next sample; the reason when it cannot be taken."""
        reason = self._refusal("setpoint")
        if reason is None:
            self._queue.append((None, SetpointCommand(None, value)))
        return reason

    def offer_trajectory(
        self, stamp_ns: int | None, points: Sequence[TrajectoryPointValues]
    ) -> str | None:
        """Queue a trajectory stamped ``stamp_ns`` (None: now); the reason when it cannot be
        taken."""
        reason = self._refusal("trajectory")
        if reason is None:
            pts = tuple(TrajectoryPoint(*p) for p in points)
            self._queue.append((stamp_ns, TrajectoryCommand(None, pts)))
        return reason

    def at(self, t: float, origin_ns: int, x3: float) -> tuple[Derivatives | None, list[str]]:
        """The reference at sample time ``t`` [s] (None: the paper's) and the refusals.

        ``origin_ns`` is t0's stamp; ``x3`` the estimate x̂3 now (held at the first sample).
        """
        ref = self.reference
        if ref is None:
            return None, []
        for cmd_ns, cmd in self._queue:
            when = None if cmd_ns is None else self.time_of(cmd_ns, origin_ns)
            if when is None:  # from this sample on (CommandedReference.at)
                value = cmd.value if isinstance(cmd, SetpointCommand) else None
                self.applied.append((ref.source, t, value))
            if isinstance(cmd, TrajectoryCommand):
                ref.schedule(TrajectoryCommand(when, cmd.points))
            else:
                ref.schedule(SetpointCommand(when, cmd.value))
        self._queue.clear()
        out = ref.at(t, x3)
        refusals = list(ref.refusals)
        ref.refusals.clear()
        return out, refusals

    def restart(self, scenario: object) -> None:
        """A fresh reference (at the start, and when the input stream restarted); the
        queue is kept."""
        settings = getattr(scenario, "reference", None)
        self.reference = (
            CommandedReference(settings, self.dt)
            if settings is not None and settings.commanded
            else None
        )


def decode_path(msg: Any) -> tuple[int | None, tuple[tuple[float, float], ...]]:
    """``controller/path`` (nav_msgs/Path) → (header.stamp [ns] or None when 0, waypoints).

    Raises
    ------
    MessageRejected
        ``header.frame_id`` not ``odom`` (or empty), a pose in another frame, a position not
        finite, one waypoint, two consecutive ones that coincide.
    """
    frame = str(msg.header.frame_id)
    if frame not in ("odom", ""):
        raise MessageRejected(f"path in frame {frame!r}: the controller follows paths in 'odom'")
    pts = []
    for i, ps in enumerate(msg.poses):
        pf = str(ps.header.frame_id)
        if pf not in ("", "odom"):
            raise MessageRejected(f"pose {i} in frame {pf!r}, not 'odom'")
        pts.append((float(ps.pose.position.x), float(ps.pose.position.y)))
    try:
        waypoints = check_waypoints(pts)
    except ValueError as exc:
        raise MessageRejected(str(exc)) from None
    stamp = int(msg.header.stamp.sec) * NS_PER_S + int(msg.header.stamp.nanosec)
    return (stamp or None), waypoints


class PathInbox(_Inbox[tuple[tuple[float, float], ...]]):
    """Queued paths of the vessel's controller and the follower they command.

    Parameters as :class:`_Inbox`: the scenario's ``path_reference`` settings (a USV
    scenario's) choose the source.
    """

    follower: PathFollower | None

    @property
    def source(self) -> str:
        """``paper`` or ``path``."""
        return "paper" if self.follower is None else "path"

    def offer(
        self, stamp_ns: int | None, waypoints: tuple[tuple[float, float], ...]
    ) -> str | None:
        """Queue a path stamped ``stamp_ns`` (None: now); the reason when it cannot be taken."""
        if self.follower is None:
            return "a path, but reference_source is 'paper'"
        self._queue.append((stamp_ns, waypoints))
        return None

    def control(
        self, s: Any, t: float, origin_ns: int, gains: Any, params: Any
    ) -> tuple[USVControlOutput, list[str]]:
        """The follower's output at sample time ``t`` [s] and the refusals (``origin_ns``:
        t0's stamp, as :meth:`time_of`)."""
        f = self.follower
        assert f is not None
        for stamp_ns, wps in self._queue:
            when = None if stamp_ns is None else self.time_of(stamp_ns, origin_ns)
            f.schedule(PathCommand(when, wps))
        self._queue.clear()
        out = f.control(s, t, gains, params)
        refusals = list(f.refusals)
        f.refusals.clear()
        return out, refusals

    def restart(self, scenario: object) -> None:
        """A fresh follower (at the start, and when the input stream restarted); the queue
        is kept."""
        settings = getattr(scenario, "path_reference", None)
        self.follower = (
            PathFollower(settings, self.dt)
            if settings is not None and settings.commanded
            else None
        )
