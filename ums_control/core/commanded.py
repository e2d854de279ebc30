"""The reference a user commands: trajectories and setpoints applied sample by sample (issue 26).

What the controller follows when its ``reference_source`` is not ``paper`` (docs/design.md
§1.4). One object, :class:`CommandedReference`, serves the offline simulator and the
controller node alike, so a lock-step run that receives a command on a topic equals
``ums-control simulate --reference`` of the same command bit for bit: both schedule the same
commands and evaluate the reference at the same sample times t_k = k·dt.

* ``trajectory``: a :class:`~ums_control.core.trajectory.Trajectory` holding x̂3 at the
  first sample (the hold at activation of ros2_controllers' joint_trajectory_controller); a
  trajectory received for time t_r replaces the rest of the current one from t_r on
  (:meth:`~ums_control.core.trajectory.Trajectory.replace`), applied at the first sample
  t_k ≥ t_r; after its last point its last position is held.
* ``setpoint``: the prefilter :class:`~ums_control.core.reference_model.ReferenceModel`,
  at rest on x̂3 at the first sample, stepped once per sample; a setpoint for time t is the
  filter's target from the first sample t_k ≥ t on (as
  :meth:`~ums_control.core.reference_model.SetpointReference.build`).

A command with no time (``None``: a ``std_msgs`` setpoint, or a trajectory stamped 0) takes
the time of the next sample evaluated: it applies from that sample on (the samples before it,
and the filter's step into it, are unchanged). A trajectory the reference cannot take (a
jump at time 0, a peak beyond the velocity or acceleration limit) is refused when it comes due:
the current reference is kept and the reason is queued in :attr:`CommandedReference.refusals`.

Imports: numpy only (pure core).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from ._ops import Real
from .fjm import FJMParams, FJMReference
from .reference_model import FilterState, ReferenceModel
from .references import Derivatives, fjm_feedforward, reference_peaks
from .trajectory import Trajectory, TrajectoryPoint

__all__ = [
    "REFERENCE_SOURCES",
    "Command",
    "CommandedPeaks",
    "CommandedReference",
    "ReferenceSettings",
    "SetpointCommand",
    "TrajectoryCommand",
    "commanded_peaks",
    "fjm_desired",
    "peaks_of",
    "sample_commanded",
]

ReferenceSource = Literal["paper", "setpoint", "trajectory"]
REFERENCE_SOURCES: tuple[str, ...] = ("paper", "setpoint", "trajectory")

_DUE = 1e-9
"""A command is due at t_k when its time ≤ t_k + 1e-9·dt (times rounded to ns tolerated)."""


@dataclass(frozen=True)
class ReferenceSettings:
    """Where the controller's reference of the unactuated coordinate comes from.

    Attributes
    ----------
    source : {"paper", "setpoint", "trajectory"}
        ``paper``: the scenario's own reference (the FJM's x3d = 0.5 sin t + sin 0.5t, a
        class-(1) file's ``system.x3d``), bit for bit as before; ``setpoint`` and
        ``trajectory``: commanded (:class:`CommandedReference`).
    bandwidth : float
        ω of the setpoint prefilter ω⁵/(s + ω)⁵ [rad/s].
    max_velocity : float
        |ẋ3d| limit [rad/s]: the setpoint's rate limit; a trajectory beyond it is refused.
        0: none.
    max_acceleration : float
        |ẍ3d| limit [rad/s²], likewise. 0: none.
    """

    source: ReferenceSource = "paper"
    bandwidth: float = 2.0
    max_velocity: float = 0.0
    max_acceleration: float = 0.0

    @property
    def commanded(self) -> bool:
        """The reference comes from commands, not from the scenario."""
        return self.source != "paper"

    def model(self, dt: float) -> ReferenceModel:
        """The setpoint prefilter at sample period ``dt`` [s] (0 limits → none)."""
        return ReferenceModel(
            bandwidth=self.bandwidth,
            dt=dt,
            max_velocity=self.max_velocity or math.inf,
            max_acceleration=self.max_acceleration or math.inf,
        )


def fjm_desired(d: Derivatives, p: FJMParams, kind: str = "feedforward") -> FJMReference:
    """Desired FJM state from x3d and its four derivatives ``d`` (docs/design.md §1.1).

    ``feedforward``: :func:`~ums_control.core.references.fjm_feedforward` (the flat
    output); ``naive``: x1d = x3d, as :func:`~ums_control.core.fjm.reference`.
    """
    q, qd, qdd, _, _ = d
    if kind == "naive":
        return FJMReference(q, qd, qdd, q, qd, qdd)
    return fjm_feedforward(_Fixed(d), 0.0, p)


@dataclass(frozen=True)
class _Fixed:
    """A :class:`~.references.Reference` returning given derivatives (for the feed-forward)."""

    d: Derivatives

    def derivatives(self, t: Real) -> Derivatives:
        return self.d


@dataclass(frozen=True)
class TrajectoryCommand:
    """A trajectory for time ``time`` [s] (None: the next sample), as a JointTrajectory.

    Attributes
    ----------
    time : float or None
        When it is received: ``time_from_start`` counts from it [s].
    points : tuple of TrajectoryPoint
    """

    time: float | None
    points: tuple[TrajectoryPoint, ...]


@dataclass(frozen=True)
class SetpointCommand:
    """A setpoint ``value`` [rad] from the first sample at or after ``time`` [s] (None: next)."""

    time: float | None
    value: float


Command = TrajectoryCommand | SetpointCommand
"""What a user sends the controller (a topic message, an entry of ``--reference``)."""


@dataclass(frozen=True)
class _Pending:
    time: float | None
    order: int
    trajectory: tuple[TrajectoryPoint, ...] | None
    setpoint: float | None


class CommandedReference:
    """x3d and four derivatives from commands, evaluated at increasing sample times.

    Parameters
    ----------
    settings : ReferenceSettings
        ``setpoint`` or ``trajectory`` (``paper`` is refused: nothing to command).
    dt : float
        Sample period [s] (the filter's step; the grid of the limit checks).

    Notes
    -----
    :meth:`at` must be called with non-decreasing times; the first call fixes the hold
    position (the controller's x̂3 at its first sample) and the time origin of the filter.
    """

    def __init__(self, settings: ReferenceSettings, dt: float) -> None:
        if not settings.commanded:
            raise ValueError("reference_source 'paper' takes no commands")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt = {dt} s must be finite and > 0")
        self.settings = settings
        self.dt = float(dt)
        self.refusals: list[str] = []
        self._pending: list[_Pending] = []
        self._order = 0
        self._started = False
        self._t0 = 0.0
        self._last_t = -math.inf
        self.trajectory: Trajectory | None = None
        self._model = settings.model(dt) if settings.source == "setpoint" else None
        self._filter: FilterState | None = None
        self._k = 0
        self._target = 0.0

    @property
    def source(self) -> str:
        """``setpoint`` or ``trajectory``."""
        return self.settings.source

    @property
    def started(self) -> bool:
        """The first sample has been evaluated (the hold position is fixed)."""
        return self._started

    # ------------------------------------------------------------------ commands

    def schedule(self, command: Command) -> None:
        """Queue ``command`` (:meth:`schedule_trajectory` or :meth:`schedule_setpoint`)."""
        if isinstance(command, TrajectoryCommand):
            self.schedule_trajectory(command.time, command.points)
        else:
            self.schedule_setpoint(command.time, command.value)

    def schedule_trajectory(self, time: float | None, points: Sequence[TrajectoryPoint]) -> None:
        """Points received for time ``time`` [s] (None: the next sample) replace the rest.

        Raises
        ------
        ValueError
            The source is not ``trajectory``, or ``time`` is not finite.
        """
        if self.source != "trajectory":
            raise ValueError(f"a trajectory, but reference_source is {self.source!r}")
        self._schedule(time, tuple(points), None)

    def schedule_setpoint(self, time: float | None, value: float) -> None:
        """The setpoint ``value`` [rad] from the first sample at or after ``time`` [s].

        Raises
        ------
        ValueError
            The source is not ``setpoint``, or ``time`` or ``value`` is not finite.
        """
        if self.source != "setpoint":
            raise ValueError(f"a setpoint, but reference_source is {self.source!r}")
        if not math.isfinite(value):
            raise ValueError(f"setpoint {value} is not finite")
        self._schedule(time, None, float(value))

    def _schedule(
        self, time: float | None, points: tuple[TrajectoryPoint, ...] | None, value: float | None
    ) -> None:
        if time is not None and not math.isfinite(time):
            raise ValueError(f"command time {time} s is not finite")
        self._pending.append(_Pending(time, self._order, points, value))
        self._order += 1
        self._pending.sort(key=lambda c: (-math.inf if c.time is None else c.time, c.order))

    # ------------------------------------------------------------------ evaluation

    def at(self, t: float, position: float) -> Derivatives:
        """(x3d, ẋ3d, ẍ3d, x3d''', x3d'''') at sample time ``t`` [s], due commands applied.

        Parameters
        ----------
        t : float
            Sample time [s], not before the previous call's.
        position : float
            x̂3 now [rad]: used once, at the first call, as the position to hold.
        """
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"reference asked at t = {t} s")
        if not self._started:
            self._start(t, float(position))
        previous = self._last_t
        if t < previous:
            raise ValueError(f"reference asked at t = {t:g} s, before {previous:g} s")
        self._last_t = t
        self._pending = [  # a command without a time: from this sample on
            c if c.time is not None else _Pending(t, c.order, c.trajectory, c.setpoint)
            for c in self._pending
        ]
        self._pending.sort(key=lambda c: (t if c.time is None else c.time, c.order))
        if self._model is not None:
            return self._setpoint_at(t)
        self._apply_trajectories(t, previous)
        assert self.trajectory is not None
        return self.trajectory.state(t)

    def _start(self, t: float, position: float) -> None:
        if not math.isfinite(position):
            position = 0.0
        self._started = True
        self._t0 = t
        if self._model is not None:
            self._filter = self._model.at_rest(position)
            self._target = position
        else:
            self.trajectory = Trajectory.hold(position, t)

    def _due(self, t: float) -> list[_Pending]:
        tol = _DUE * self.dt
        due = [c for c in self._pending if c.time is None or c.time <= t + tol]
        if due:
            self._pending = self._pending[len(due) :]
        return due

    def _apply_trajectories(self, t: float, previous: float) -> None:
        """Replace at t_r = the command's time, or at ``t`` when it has none or names a time
        the reference was already followed at (≤ the previous sample): counted from now."""
        assert self.trajectory is not None
        for cmd in self._due(t):
            assert cmd.trajectory is not None
            late = cmd.time is None or cmd.time <= previous or cmd.time < self._t0
            t_r = t if late or cmd.time is None else cmd.time
            try:
                new = self.trajectory.replace(t_r, cmd.trajectory)
                self._check_limits(new, t_r)
            except ValueError as exc:
                self.refusals.append(f"trajectory for t = {t_r:g} s refused: {exc}")
                continue
            self.trajectory = new

    def _check_limits(self, traj: Trajectory, t_r: float) -> None:
        s = self.settings
        if not (s.max_velocity or s.max_acceleration):
            return
        _, v, a, _, _ = reference_peaks(traj, t_r, max(traj.end_time, t_r), self.dt)
        if s.max_velocity and v > s.max_velocity:
            raise ValueError(
                f"its peak velocity {v:.4g} rad/s exceeds reference_max_velocity "
                f"{s.max_velocity:g} rad/s"
            )
        if s.max_acceleration and a > s.max_acceleration:
            raise ValueError(
                f"its peak acceleration {a:.4g} rad/s^2 exceeds reference_max_acceleration "
                f"{s.max_acceleration:g} rad/s^2"
            )

    def _sample_time(self, k: int) -> float:
        return self._t0 + k * self.dt

    def _setpoint_at(self, t: float) -> Derivatives:
        model, state = self._model, self._filter
        assert model is not None and state is not None
        k_now = int(math.floor((t - self._t0) / self.dt + _DUE))
        while True:
            for cmd in self._due(self._sample_time(self._k)):
                assert cmd.setpoint is not None
                self._target = cmd.setpoint
            if self._k >= k_now:
                break
            state = model.step(state, self._target)
            self._k += 1
        self._filter = state
        tau = t - self._sample_time(self._k)
        if tau <= 0.0:
            z = state.z
            return (z[0], z[1], z[2], z[3], z[4])
        rho = model.input_rate(state.u, self._target)
        out = model._propagate(
            np.asarray(state.z), state.u, rho, model.transition(min(tau, self.dt)), tau
        )
        return (float(out[0]), float(out[1]), float(out[2]), float(out[3]), float(out[4]))


@dataclass(frozen=True)
class CommandedPeaks:
    """Peaks of a commanded reference over a run, sampled at t_k = k·dt (``check-gains``).

    Attributes
    ----------
    effort : float
        max |u_ff| [N·m]: the torque the nominal FJM needs to follow it exactly
        (:func:`~ums_control.core.references.feedforward_effort`).
    effort_time : float
        Time of that sample [s].
    velocity, acceleration : float
        max |ẋ3d| [rad/s], max |ẍ3d| [rad/s²].
    """

    effort: float
    effort_time: float
    velocity: float
    acceleration: float


def sample_commanded(
    settings: ReferenceSettings,
    commands: Sequence[Command],
    position: float,
    duration: float,
    dt: float,
) -> npt.NDArray[np.float64]:
    """x3d and its four derivatives, shape (N+1, 5), every ``dt`` over ``duration`` [s] of
    the reference ``commands`` make, held at ``position`` from t = 0.

    Raises
    ------
    ValueError
        A command the reference refuses (its reason).
    """
    cref = CommandedReference(settings, dt)
    for c in commands:
        cref.schedule(c)
    n = int(round(duration / dt))
    d = np.empty((n + 1, 5))
    for k in range(n + 1):
        d[k] = cref.at(k * dt, position)
        if cref.refusals:
            raise ValueError(cref.refusals[0])
    return d


def peaks_of(u: npt.NDArray[Any], d: npt.NDArray[np.float64], dt: float) -> CommandedPeaks:
    """The peaks of the feed-forward effort ``|u|`` (N+1,) along the reference samples ``d``
    (:func:`sample_commanded`) taken every ``dt``.

    Raises
    ------
    ValueError
        A feed-forward not finite.
    """
    if not np.all(np.isfinite(u)):
        raise ValueError("the feed-forward effort of the reference is not finite")
    i = int(np.argmax(u))
    return CommandedPeaks(
        effort=float(u[i]),
        effort_time=i * dt,
        velocity=float(np.max(np.abs(d[:, 1]))),
        acceleration=float(np.max(np.abs(d[:, 2]))),
    )


def commanded_peaks(
    settings: ReferenceSettings,
    commands: Sequence[Command],
    p: FJMParams,
    position: float,
    duration: float,
    dt: float,
) -> CommandedPeaks:
    """Peaks of the reference ``commands`` make, held at ``position`` [rad] from t = 0.

    Raises
    ------
    ValueError
        A command the reference refuses (its reason), or a feed-forward not finite.
    """
    from .fjm import f1

    d = sample_commanded(settings, commands, position, duration, dt)
    cols = (d[:, 0], d[:, 1], d[:, 2], d[:, 3], d[:, 4])
    r = fjm_desired(cols, p)
    return peaks_of(np.abs((r.x2d_dot - f1(r.x1d, r.x2d, r.x3d, p)) / p.input_gain), d, dt)
