"""Joint messages of the FJM: ``joint_states``, effort commands, references (docs/design.md §7).

``sensor_msgs/JointState`` (measurement, ground truth, estimate), the one-value
``effort_controller/commands`` and ``controller/setpoint``, and the
``controller/joint_trajectory`` of the unactuated joint. Joint names in another order
are mapped by name; other joints are ignored (docs/design.md §7.1).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

from .checks import MessageRejected, finite_scalar, float_array, one_value
from .names import JOINT_NAMES
from .stamps import NS_PER_S, fill_stamp_ns, stamp_to_ns

_NAME_ORDER_CACHE: dict[tuple[tuple[str, ...], tuple[str, ...]], tuple[int, ...]] = {}


def joint_order(names: Sequence[str], expected: Sequence[str] = JOINT_NAMES) -> tuple[int, ...]:
    """Index in ``names`` of each of ``expected`` (any order; other joints are ignored).

    A robot's ``joint_states`` may carry more joints than the FJM's two (a gripper,
    a passive wheel): they are ignored (docs/design.md §7.1).

    Raises
    ------
    MessageRejected
        An expected name is missing or appears more than once.
    """
    key = tuple(str(n) for n in names)
    want = tuple(expected)
    if key == want:
        return tuple(range(len(key)))
    cache_key = (key, want)
    cached = _NAME_ORDER_CACHE.get(cache_key)
    if cached is not None:
        return cached
    missing = [n for n in want if n not in key]
    if missing:
        raise MessageRejected(f"missing joint names {missing} (got {list(key)})")
    duplicated = [n for n in want if key.count(n) > 1]
    if duplicated:
        raise MessageRejected(f"duplicated joint names {duplicated} in {list(key)}")
    order = tuple(key.index(n) for n in want)
    if len(_NAME_ORDER_CACHE) < 64:
        _NAME_ORDER_CACHE[cache_key] = order
    return order


def _per_joint(
    values: Sequence[float], order: tuple[int, ...], n_names: int, what: str
) -> tuple[float, ...]:
    """The values of the joints in ``order`` (one value per name required, finite)."""
    if len(values) != n_names:
        raise MessageRejected(f"{what} has {len(values)} values for {n_names} joints")
    out = tuple(float(values[i]) for i in order)
    for i, v in zip(order, out, strict=True):
        if not math.isfinite(v):
            raise MessageRejected(f"{what}[{i}] is not finite ({v})")
    return out


class Measurement(NamedTuple):
    """A decoded ``joint_states`` sample (docs/design.md §7, §7.1).

    Attributes
    ----------
    stamp_ns : int
        Stamp [ns]: the sample time t_k from our plant, the source's clock otherwise.
    y1, y3 : float
        Measured motor and link angles q_m, q_l [rad].
    effort : float or None
        The motor joint's effort field: the torque applied over the last interval,
        u_{k-1} [N·m], from our plant; a measured torque from a robot; NaN where the
        robot has no effort interface (ros2_control's joint_state_broadcaster fills
        missing interfaces with NaN); None when the message has no effort field.
    """

    stamp_ns: int
    y1: float
    y3: float
    effort: float | None


class JointSample(NamedTuple):
    """A decoded full-state JointState (``ground_truth`` or ``estimate``).

    Attributes
    ----------
    stamp_ns : int
    state : tuple of 4 floats
        (q_m, dq_m, q_l, dq_l) [rad, rad/s] (x or x̂).
    effort : float or None
        Motor torque u_{k-1} [N·m] where the message carries one.
    """

    stamp_ns: int
    state: tuple[float, float, float, float]
    effort: float | None


def decode_measurement(msg: Any, names: Sequence[str] = JOINT_NAMES) -> Measurement:
    """``joint_states`` → (stamp, y1, y3, motor effort).

    ``names`` = (motor joint, link joint). ``position`` holds one finite value per
    joint of the message (joints not in ``names`` are ignored, any order);
    ``velocity`` is ignored (the FJM has no velocity sensor, docs/design.md §1) and may be
    empty; ``effort`` is empty or one value per joint: the motor's is returned as
    is (NaN included: the caller decides, docs/design.md §7.1), the link's is ignored.

    Raises
    ------
    MessageRejected
    """
    n = len(msg.name)
    order = joint_order(msg.name, names)
    y1, y3 = _per_joint(msg.position, order, n, "position")
    efforts = msg.effort
    effort: float | None = None
    if len(efforts):
        if len(efforts) != n:
            raise MessageRejected(f"effort has {len(efforts)} values for {n} joints")
        effort = float(efforts[order[0]])
    return Measurement(stamp_to_ns(msg.header.stamp), y1, y3, effort)


def decode_joint_sample(
    msg: Any, *, need_effort: bool = False, names: Sequence[str] = JOINT_NAMES
) -> JointSample:
    """A full-state JointState (``ground_truth`` / ``estimate``) → (stamp, x, effort).

    Raises
    ------
    MessageRejected
    """
    n = len(msg.name)
    order = joint_order(msg.name, names)
    q1, q3 = _per_joint(msg.position, order, n, "position")
    v1, v3 = _per_joint(msg.velocity, order, n, "velocity")
    effort: float | None = None
    if need_effort or len(msg.effort):
        effort = _per_joint(msg.effort, order, n, "effort")[0]
    return JointSample(stamp_to_ns(msg.header.stamp), (q1, v1, q3, v3), effort)


def decode_estimate(msg: Any, names: Sequence[str] = JOINT_NAMES) -> JointSample:
    """``joint_states/estimate`` → (stamp, x̂ = (x̂1, x̂2, x̂3, x̂4), None)."""
    return decode_joint_sample(msg, names=names)


def decode_ground_truth(msg: Any, names: Sequence[str] = JOINT_NAMES) -> JointSample:
    """``joint_states/ground_truth`` → (stamp, x = (x1, x2, x3, x4), u_{k-1})."""
    return decode_joint_sample(msg, need_effort=True, names=names)


def _fill_joint_state(
    msg: Any,
    stamp_ns: int,
    position: Sequence[float],
    velocity: Sequence[float],
    effort: Sequence[float],
    names: Sequence[str] = JOINT_NAMES,
) -> None:
    fill_stamp_ns(msg.header.stamp, stamp_ns)
    if list(msg.name) != list(names):
        msg.name = list(names)
    msg.position = float_array(msg.position, position)
    msg.velocity = float_array(msg.velocity, velocity)
    msg.effort = float_array(msg.effort, effort)


def fill_measurement(
    msg: Any,
    k: int,
    dt_ns: int,
    y1: float,
    y3: float,
    effort: float,
    names: Sequence[str] = JOINT_NAMES,
) -> None:
    """``joint_states`` of sample ``k``: position (q_m, q_l), effort (u_{k-1}, 0), no velocity.

    ``effort`` holds one value per joint as JointState requires: the motor's torque
    applied over [t_{k-1}, t_k) and 0 for the unactuated link (docs/design.md §7).
    ``names``: the (actuated, unactuated) joints (a class-(1) file's ``joint_names``).
    """
    _fill_joint_state(msg, k * dt_ns, (y1, y3), (), (effort, 0.0), names)


def fill_ground_truth(
    msg: Any,
    k: int,
    dt_ns: int,
    state: Sequence[float],
    effort: float,
    names: Sequence[str] = JOINT_NAMES,
) -> None:
    """``joint_states/ground_truth`` of sample ``k``: the full state and u_{k-1}."""
    x1, x2, x3, x4 = state
    _fill_joint_state(msg, k * dt_ns, (x1, x3), (x2, x4), (effort, 0.0), names)


def fill_estimate(msg: Any, k: int, dt_ns: int, xh: Sequence[float]) -> None:
    """``joint_states/estimate`` of sample ``k``: positions (x̂1, x̂3), velocities (x̂2, x̂4)."""
    fill_estimate_ns(msg, k * dt_ns, xh)


def fill_estimate_ns(
    msg: Any,
    stamp_ns: int,
    xh: Sequence[float],
    names: Sequence[str] = JOINT_NAMES,
    disturbance: Sequence[float] | None = None,
) -> None:
    """``joint_states/estimate`` stamped ``stamp_ns`` (the measurement's stamp, design.md §7.1).

    ``disturbance``: the disturbance observer's (d̂_m, d̂_l) [N·m] (extension, not in the
    paper; docs/design.md §1.6), sent as the effort per joint; None: no effort.
    """
    x1, x2, x3, x4 = xh
    effort = () if disturbance is None else tuple(disturbance)
    _fill_joint_state(msg, stamp_ns, (x1, x3), (x2, x4), effort, names)


def decode_estimate_disturbance(
    msg: Any, names: Sequence[str] = JOINT_NAMES
) -> tuple[float, float] | None:
    """The estimate's effort as the disturbance observer's (d̂_m, d̂_l) [N·m]
    (docs/design.md §1.6); None when the estimate carries no effort.

    Raises
    ------
    MessageRejected
        Not one finite value per joint.
    """
    if not len(msg.effort):
        return None
    order = joint_order(msg.name, names)
    d_m, d_l = _per_joint(msg.effort, order, len(msg.name), "effort")
    return (d_m, d_l)


def decode_effort_command(msg: Any) -> float:
    """``effort_controller/commands`` (Float64MultiArray, one value) → u [N·m].

    Raises
    ------
    MessageRejected
        Not exactly one value, or not finite.
    """
    return one_value(msg, "effort command", " (motor)")


def fill_effort_command(msg: Any, u: float) -> None:
    """``effort_controller/commands`` holding the single motor torque ``u``."""
    msg.data = float_array(msg.data, (u,))


class TrajectoryPointValues(NamedTuple):
    """One point of a decoded trajectory, for the unactuated joint.

    ``time_from_start`` [s] (nanoseconds / 1e9), ``position`` [rad], ``velocity`` and
    ``acceleration`` [rad/s, rad/s²] or None when the point carries none.
    """

    time_from_start: float
    position: float
    velocity: float | None
    acceleration: float | None


def decode_setpoint(msg: Any) -> float:
    """``controller/setpoint`` (Float64MultiArray, one value) → the setpoint [rad].

    Raises
    ------
    MessageRejected
        Not exactly one value, or not finite.
    """
    return one_value(msg, "setpoint")


def decode_joint_trajectory(
    msg: Any, joint: str
) -> tuple[int | None, tuple[TrajectoryPointValues, ...]]:
    """``controller/joint_trajectory`` → (header.stamp [ns] or None when 0, the points of
    ``joint``).

    Raises
    ------
    MessageRejected
        ``joint`` not in ``joint_names`` (or named twice), no points, a point whose
        positions, velocities or accelerations do not have one value per joint, a value or
        a time not finite or negative.
    """
    names = list(msg.joint_names)
    if names.count(joint) != 1:
        raise MessageRejected(f"joint_names {names} must name the unactuated joint {joint!r} once")
    i, n = names.index(joint), len(names)
    if len(msg.points) == 0:
        raise MessageRejected("trajectory has no points (to stop, send one point to hold)")
    out = []
    for j, pt in enumerate(msg.points):
        if len(pt.positions) != n:
            raise MessageRejected(f"point {j}: {len(pt.positions)} positions for {n} joints")
        opt = []
        for key in ("velocities", "accelerations"):
            vals = getattr(pt, key)
            if len(vals) not in (0, n):
                raise MessageRejected(f"point {j}: {len(vals)} {key} for {n} joints")
            opt.append(finite_scalar(vals[i], f"point {j} {key}") if len(vals) else None)
        d = pt.time_from_start
        ns = int(d.sec) * NS_PER_S + int(d.nanosec)
        if ns < 0:
            raise MessageRejected(f"point {j}: time_from_start is negative")
        pos = finite_scalar(pt.positions[i], f"point {j} position")
        out.append(TrajectoryPointValues(ns / NS_PER_S, pos, opt[0], opt[1]))
    stamp = stamp_to_ns(msg.header.stamp)
    return (None if stamp == 0 else stamp), tuple(out)
