"""The controller node's reference commands: messages in, the commanded reference out.

What :class:`~ums_control.ros.controller_node.ControllerNode` does with
``controller/setpoint`` and ``controller/joint_trajectory`` (docs/design.md §1.4), without
rclpy: a decoded message is queued with its stamp (nanoseconds, or None for "now"); at each
sample the queue is scheduled into the :class:`~ums_control.core.commanded.CommandedReference`
— the object the offline simulator steps — with each stamp turned into a time since the
controller's t0 as the input stamps are (``k * dt`` on the sample grid,
:meth:`~ums_control.interface.StampTracker.time_of`), so a lock-step run equals
``simulate --reference`` bit for bit.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..core.commanded import CommandedReference, SetpointCommand, TrajectoryCommand
from ..core.references import Derivatives
from ..core.trajectory import TrajectoryPoint
from ..interface import NS_PER_S, TrajectoryPointValues

__all__ = ["ReferenceInbox"]


class ReferenceInbox:
    """Queued reference commands of one controller and the reference they command.

    Parameters
    ----------
    scenario : object
        The controller's scenario; its ``reference`` settings (an FJM scenario's) choose the
        source; none, or ``paper``: nothing is commanded.
    dt : float
        Sample period [s].
    dt_ns : int
        Sample period [ns] (the grid of the stamps).
    """

    def __init__(self, scenario: object, dt: float, dt_ns: int) -> None:
        settings = getattr(scenario, "reference", None)
        self.reference: CommandedReference | None = (
            CommandedReference(settings, dt)
            if settings is not None and settings.commanded
            else None
        )
        self.dt, self.dt_ns = dt, dt_ns
        self._queue: list[tuple[int | None, TrajectoryCommand | SetpointCommand]] = []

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

    def time_of(self, stamp_ns: int, origin_ns: int) -> float:
        """A stamp as a time since t0 [s]: ``k * dt`` on the sample grid, else ns / 1e9."""
        k, rem = divmod(stamp_ns - origin_ns, self.dt_ns)
        return k * self.dt if rem == 0 else (stamp_ns - origin_ns) / NS_PER_S

    def at(self, t: float, origin_ns: int, x3: float) -> tuple[Derivatives | None, list[str]]:
        """The reference at sample time ``t`` [s] (None: the paper's) and the refusals.

        ``origin_ns`` is t0's stamp; ``x3`` the estimate x̂3 now (held at the first sample).
        """
        ref = self.reference
        if ref is None:
            return None, []
        for cmd_ns, cmd in self._queue:
            when = None if cmd_ns is None else self.time_of(cmd_ns, origin_ns)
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
        """A fresh reference (the input stream restarted); the queue is kept."""
        self.reference = ReferenceInbox(scenario, self.dt, self.dt_ns).reference
