"""Vessel messages of the USV: ``odom`` and ``cmd_wrench``, yaw quaternions (docs/design.md §7).

``nav_msgs/Odometry`` (pose in ``odom``, twist in ``base_link``, REP-105) and
``geometry_msgs/WrenchStamped`` (τu = force.x, τr = torque.z); the heading travels as
a quaternion that decodes to ψ bit for bit (:func:`yaw_quaternion`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Final, NamedTuple

from .checks import MessageRejected, finite
from .names import BASE_FRAME, ODOM_FRAME
from .stamps import fill_stamp, fill_stamp_ns, stamp_to_ns


class USVSample(NamedTuple):
    """A decoded ``odom`` sample.

    Attributes
    ----------
    stamp_ns : int
    state : tuple of 6 floats
        (x, y, ψ, u, v, r); ψ is the principal value in (−π, π] (see
        :func:`unwrap_angle`).
    """

    stamp_ns: int
    state: tuple[float, float, float, float, float, float]


class Wrench(NamedTuple):
    """A decoded ``cmd_wrench``: stamp [ns], τu [N], τr [N·m]."""

    stamp_ns: int
    tau_u: float
    tau_r: float


def _nudged(v: float, steps: int) -> float:
    for _ in range(abs(steps)):
        v = math.nextafter(v, math.inf if steps > 0 else -math.inf)
    return v


_NUDGES: Final = tuple(
    sorted(
        ((dz, dw) for dz in range(-2, 3) for dw in range(-2, 3) if (dz, dw) != (0, 0)),
        key=lambda d: (abs(d[0]) + abs(d[1]), d),
    )
)


def yaw_quaternion(psi: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``psi`` about z (REP-103) that decodes to ``psi`` exactly.

    (sin(ψ/2), cos(ψ/2)) decodes back to ψ to within an ulp; for ψ in (−π, π] the
    encoder moves z or w by an ulp or two (the quaternion stays unit to 1e-16) until
    :func:`quaternion_yaw` returns ψ bit for bit, so odometry carries the heading
    losslessly and a lock-step USV run equals the offline one exactly.
    """
    half = 0.5 * psi
    z, w = math.sin(half), math.cos(half)
    if not (-math.pi < psi <= math.pi) or quaternion_yaw(0.0, 0.0, z, w) == psi:
        return (0.0, 0.0, z, w)
    for dz, dw in _NUDGES:
        zz, ww = _nudged(z, dz), _nudged(w, dw)
        if quaternion_yaw(0.0, 0.0, zz, ww) == psi:
            return (0.0, 0.0, zz, ww)
    return (0.0, 0.0, z, w)


def quaternion_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw of a quaternion; for a pure yaw ``2·atan2(z, w)`` (the tighter round trip)."""
    if x == 0.0 and y == 0.0:
        psi = 2.0 * math.atan2(z, w)
        if psi > math.pi:
            psi -= 2.0 * math.pi
        elif psi <= -math.pi:
            psi += 2.0 * math.pi
        return psi
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def unwrap_angle(psi: float, previous: float | None) -> float:
    """``psi`` plus the multiple of 2π closest to ``previous`` (continuity of ψ).

    Odometry carries the heading as a quaternion, i.e. modulo 2π; the USV
    controller needs the continuous ψ (z3 = ψ, Eq. 51).
    """
    if previous is None:
        return psi
    turns = round((previous - psi) / (2.0 * math.pi))
    return psi + turns * 2.0 * math.pi if turns else psi


def decode_odometry(msg: Any) -> USVSample:
    """``odom`` (nav_msgs/Odometry) → (stamp, (x, y, ψ, u, v, r)).

    Pose in the ``odom`` frame, twist in ``base_link`` (REP-105): u = linear.x,
    v = linear.y, r = angular.z.

    Raises
    ------
    MessageRejected
        Non-finite values or a quaternion whose norm is not 1 (±1e-6).
    """
    pose = msg.pose.pose
    tw = msg.twist.twist
    px, py, _ = finite((pose.position.x, pose.position.y, pose.position.z), "position")
    qx, qy, qz, qw = finite(
        (pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w),
        "orientation",
    )
    norm2 = qx * qx + qy * qy + qz * qz + qw * qw
    if abs(norm2 - 1.0) > 2e-6:
        raise MessageRejected(f"orientation quaternion has norm {math.sqrt(norm2):.6g}, not 1")
    u, v, _ = finite((tw.linear.x, tw.linear.y, tw.linear.z), "twist.linear")
    _, _, r = finite((tw.angular.x, tw.angular.y, tw.angular.z), "twist.angular")
    psi = quaternion_yaw(qx, qy, qz, qw)
    return USVSample(stamp_to_ns(msg.header.stamp), (px, py, psi, u, v, r))


def fill_odometry(msg: Any, k: int, dt_ns: int, state: Sequence[float]) -> None:
    """``odom`` of sample ``k`` from the USV state (x, y, ψ, u, v, r)."""
    x, y, psi, u, v, r = state
    fill_stamp(msg.header.stamp, k, dt_ns)
    msg.header.frame_id = ODOM_FRAME
    msg.child_frame_id = BASE_FRAME
    p = msg.pose.pose
    p.position.x, p.position.y, p.position.z = float(x), float(y), 0.0
    o = p.orientation
    o.x, o.y, o.z, o.w = yaw_quaternion(float(psi))
    t = msg.twist.twist
    t.linear.x, t.linear.y, t.linear.z = float(u), float(v), 0.0
    t.angular.x, t.angular.y, t.angular.z = 0.0, 0.0, float(r)


def decode_wrench(msg: Any) -> Wrench:
    """``cmd_wrench`` (WrenchStamped) → (stamp, τu = force.x, τr = torque.z).

    The unactuated components (force.y, force.z, torque.x, torque.y) are ignored
    but must be finite.

    Raises
    ------
    MessageRejected
    """
    f = msg.wrench.force
    tq = msg.wrench.torque
    fx, _, _ = finite((f.x, f.y, f.z), "force")
    _, _, tz = finite((tq.x, tq.y, tq.z), "torque")
    return Wrench(stamp_to_ns(msg.header.stamp), fx, tz)


def fill_wrench(msg: Any, k: int, dt_ns: int, tau_u: float, tau_r: float) -> None:
    """``cmd_wrench`` for sample ``k`` (frame ``base_link``)."""
    fill_wrench_ns(msg, k * dt_ns, tau_u, tau_r)


def fill_wrench_ns(msg: Any, stamp_ns: int, tau_u: float, tau_r: float) -> None:
    """``cmd_wrench`` stamped ``stamp_ns`` (the odometry's stamp; frame ``base_link``)."""
    fill_stamp_ns(msg.header.stamp, stamp_ns)
    msg.header.frame_id = BASE_FRAME
    f = msg.wrench.force
    f.x, f.y, f.z = float(tau_u), 0.0, 0.0
    tq = msg.wrench.torque
    tq.x, tq.y, tq.z = 0.0, 0.0, float(tau_r)
