"""What the plant looks like, as marker geometry: pure numbers, no rclpy (docs/design.md §7).

The plant node publishes these shapes as a ``visualization_msgs/MarkerArray`` on
:data:`ums_control.interface.TOPIC_MARKERS` for RViz and Foxglove (the shipped
layouts in ``resource/foxglove/``). This module computes them from the plant's
state; :func:`fill_marker_array` writes them into message instances the caller
makes (duck-typed, like :mod:`ums_control.interface`), so the node stays a thin
adapter and the geometry is testable without ROS.

FJM (frame :data:`~ums_control.interface.FJM_MARKER_FRAME`): a pendulum seen from the
side. The link is an arm of length 2L swinging about a horizontal pivot at height
:data:`PIVOT_HEIGHT_FACTOR`·2L, its tip at pivot + 2L·(sin q, 0, −cos q), so q = 0
hangs down (the stable equilibrium of Eq. 48) and q > 0 swings toward +x; a sphere
marks the centroid at distance L (Table 1). Beside it on the pivot axis (y) are the
reference arm at x3d(t) (docs/design.md §1.1, :func:`ums_control.core.fjm.reference`; behind
the link at +y, half transparent) and the motor (in front at −y): a disc with a
pointer at the motor angle q_m (same convention), so the spring's twist q_m − q_l
shows as the angle between pointer and link. Seen from −y (the shipped Foxglove
layout's camera), +x is to the right.

USV (frame :data:`~ums_control.interface.USV_MARKER_FRAME`): the hull as an arrow at
the pose (x, y, ψ), the desired line p_d(t) = (ẋ_d·t, ẏ_d·t) over [0, T] with the
desired point at t, and the path so far (:class:`PathTrace`: bounded by decimation,
so the whole path stays, at a coarser spacing as it grows).

Display rate: a frame every :func:`marker_stride` samples (``markers.rate`` of the
plant, default :data:`DEFAULT_RATE` Hz), counted in samples, so a lock-step bag holds
the same frames at the same sample times every run.

Imports: ``core``, ``interface``; never ``rclpy``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Final

from .core.fjm import FJMParams, reference
from .core.usv import LinePath
from .interface import fill_stamp, yaw_quaternion

# visualization_msgs/Marker type and action constants (part of the message definition).
ARROW: Final = 0
SPHERE: Final = 2
CYLINDER: Final = 3
LINE_STRIP: Final = 4
TEXT_VIEW_FACING: Final = 9
ADD: Final = 0

DEFAULT_RATE: Final = 30.0
"""Default display rate of the markers [Hz]."""
PIVOT_HEIGHT_FACTOR: Final = 1.25
"""Pivot height over the frame origin in link lengths 2L (the hanging arm clears z = 0)."""
AXIS_OFFSET_FACTOR: Final = 0.2
"""Distance, in link lengths 2L, of the reference arm (+y) and the motor (−y) from the link."""
HULL_SIZE: Final = (1.5, 0.5, 0.3)
"""Hull arrow length, width, height [m] (the paper gives no dimensions)."""
PATH_POINTS: Final = 400
"""Most points of the USV path trace (:class:`PathTrace`)."""

Vec3 = tuple[float, float, float]
RGBA = tuple[float, float, float, float]

LINK_COLOR: Final[RGBA] = (0.12, 0.47, 0.71, 1.0)
REFERENCE_COLOR: Final[RGBA] = (1.0, 0.5, 0.05, 0.55)
MOTOR_COLOR: Final[RGBA] = (0.55, 0.55, 0.55, 1.0)
POINTER_COLOR: Final[RGBA] = (0.84, 0.15, 0.16, 1.0)
AXIS_COLOR: Final[RGBA] = (0.3, 0.3, 0.3, 1.0)
HULL_COLOR: Final[RGBA] = (0.12, 0.47, 0.71, 1.0)
PATH_COLOR: Final[RGBA] = (0.17, 0.63, 0.17, 1.0)
TEXT_COLOR: Final[RGBA] = (0.9, 0.9, 0.9, 1.0)

_NO_ROTATION: Final = (0.0, 0.0, 0.0, 1.0)
_Z_TO_Y: Final = (-math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5))
"""Quaternion (x, y, z, w) turning a cylinder's z axis onto the pivot axis y."""


@dataclass(frozen=True)
class Shape:
    """One ``visualization_msgs/Marker`` as numbers.

    Attributes
    ----------
    ns, id : str, int
        Marker namespace and id (a later shape with the same pair replaces it).
    kind : int
        Marker type (:data:`ARROW`, :data:`SPHERE`, :data:`CYLINDER`,
        :data:`LINE_STRIP`, :data:`TEXT_VIEW_FACING`).
    scale : (float, float, float)
        Marker scale [m] (line width in ``x`` for a line strip; text height in ``z``).
    color : (float, float, float, float)
        RGBA in [0, 1].
    position : (float, float, float)
        Pose position [m].
    orientation : (float, float, float, float)
        Pose orientation quaternion (x, y, z, w).
    points : tuple of (float, float, float)
        Vertices of a line strip [m].
    text : str
        Text of a text marker.
    """

    ns: str
    id: int
    kind: int
    scale: Vec3
    color: RGBA
    position: Vec3 = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float, float] = _NO_ROTATION
    points: tuple[Vec3, ...] = ()
    text: str = ""


def marker_stride(rate: float, display_rate: float) -> int:
    """Samples between two marker frames: round(rate / display_rate); 0 turns them off.

    Raises
    ------
    ValueError
        ``display_rate`` negative, not finite, or above rate/2 (a frame every sample
        is not a display rate).
    """
    if not (math.isfinite(display_rate) and display_rate >= 0.0):
        raise ValueError(f"must be a finite rate >= 0 Hz, got {display_rate!r}")
    if display_rate == 0.0:
        return 0
    if display_rate > 0.5 * rate:
        raise ValueError(
            f"{display_rate:g} Hz is above half the sample rate {rate:g} Hz "
            f"(at most {rate / 2:g} Hz; 0 turns the markers off)"
        )
    return max(2, round(rate / display_rate))


# --------------------------------------------------------------------------- FJM


def pivot(p: FJMParams) -> Vec3:
    """The link's pivot [m]: at :data:`PIVOT_HEIGHT_FACTOR` link lengths over the origin."""
    return (0.0, 0.0, PIVOT_HEIGHT_FACTOR * 2.0 * p.L)


def arm_point(origin: Vec3, angle: float, length: float) -> Vec3:
    """The point at ``length`` [m] from ``origin`` along an arm at ``angle`` [rad] from down."""
    return (
        origin[0] + length * math.sin(angle),
        origin[1],
        origin[2] - length * math.cos(angle),
    )


def _arm(
    ns: str, base_id: int, origin: Vec3, angle: float, p: FJMParams, color: RGBA
) -> list[Shape]:
    width = 0.04 * 2.0 * p.L
    tip = arm_point(origin, angle, 2.0 * p.L)
    centroid = arm_point(origin, angle, p.L)
    d = 2.5 * width
    return [
        Shape(ns, base_id, LINE_STRIP, (width, 0.0, 0.0), color, points=(origin, tip)),
        Shape(ns, base_id + 1, SPHERE, (d, d, d), color, position=centroid),
    ]


def fjm_shapes(t: float, state: Sequence[float], p: FJMParams) -> list[Shape]:
    """Marker shapes of the FJM at time ``t`` [s] with state (q_m, q̇_m, q_l, q̇_l).

    The reference arm is at x3d(t) of :func:`ums_control.core.fjm.reference` (the link
    reference is the same for both motor-reference options).
    """
    q_m, q_l = float(state[0]), float(state[2])
    x3d = float(reference(t, p).x3d)
    two_l = 2.0 * p.L
    o = pivot(p)
    off = AXIS_OFFSET_FACTOR * two_l
    ref_o = (o[0], o[1] + off, o[2])
    mot_o = (o[0], o[1] - off, o[2])
    radius = 0.15 * two_l
    front = (mot_o[0], mot_o[1] - 0.02 * two_l, mot_o[2])  # the pointer, before the disc
    shapes = [
        *_arm("link", 0, o, q_l, p, LINK_COLOR),
        *_arm("reference", 0, ref_o, x3d, p, REFERENCE_COLOR),
        Shape(
            "motor",
            0,
            CYLINDER,
            (2.0 * radius, 2.0 * radius, 0.02 * two_l),
            MOTOR_COLOR,
            position=mot_o,
            orientation=_Z_TO_Y,
        ),
        Shape(
            "motor",
            1,
            LINE_STRIP,
            (0.03 * two_l, 0.0, 0.0),
            POINTER_COLOR,
            points=(front, arm_point(front, q_m, radius)),
        ),
        Shape(
            "axis",
            0,
            LINE_STRIP,
            (0.015 * two_l, 0.0, 0.0),
            AXIS_COLOR,
            points=(mot_o, ref_o),
        ),
        Shape(
            "label",
            0,
            TEXT_VIEW_FACING,
            (0.0, 0.0, 0.08 * two_l),
            TEXT_COLOR,
            position=(o[0], o[1], o[2] + 0.2 * two_l),
            text=f"t = {t:.2f} s   q_l = {q_l:+.3f} rad   x3d = {x3d:+.3f} rad",
        ),
    ]
    return shapes


# --------------------------------------------------------------------------- USV


class PathTrace:
    """The vessel's path so far, bounded: at most ``max_points`` points.

    A point is kept every ``stride`` frames (1 at first); when the trace is full,
    every other point is dropped and the stride doubles, so the trace always spans
    the whole path from its first point, at a spacing that grows with the run's
    length. Deterministic in the frame sequence.
    """

    def __init__(self, max_points: int = PATH_POINTS) -> None:
        if max_points < 4:
            raise ValueError(f"max_points must be >= 4, got {max_points}")
        self.max_points = max_points
        self.points: list[Vec3] = []
        self.stride = 1
        self._frames = 0

    def add(self, x: float, y: float) -> bool:
        """Offer the position of one frame; True when the trace changed."""
        frame = self._frames
        self._frames += 1
        if frame % self.stride:
            return False
        if len(self.points) >= self.max_points:
            self.points = self.points[::2]
            self.stride *= 2
            if frame % self.stride:
                return True
        self.points.append((float(x), float(y), 0.0))
        return True


def usv_shapes(
    t: float,
    state: Sequence[float],
    path: LinePath,
    duration: float,
    trace: PathTrace | None = None,
    with_trace: bool = True,
) -> list[Shape]:
    """Marker shapes of the USV at time ``t`` [s] with state (x, y, ψ, u, v, r).

    Parameters
    ----------
    path : LinePath
        The desired line (docs/design.md §2: x_d = ẋ_d·t, y_d = ẏ_d·t, heading ψ_d).
    duration : float
        T [s]: the line is drawn over [0, T].
    trace : PathTrace, optional
        The path so far (the caller adds the frame's position first).
    with_trace : bool
        Include the trace (the node sends it only in frames that changed it).
    """
    x, y, psi = float(state[0]), float(state[1]), float(state[2])
    hull_len = HULL_SIZE[0]
    shapes = [
        Shape(
            "hull",
            0,
            ARROW,
            HULL_SIZE,
            HULL_COLOR,
            position=(x - 0.5 * hull_len * math.cos(psi), y - 0.5 * hull_len * math.sin(psi), 0.0),
            orientation=yaw_quaternion(psi),
        ),
        Shape(
            "desired",
            0,
            LINE_STRIP,
            (0.08, 0.0, 0.0),
            REFERENCE_COLOR,
            points=((0.0, 0.0, 0.0), (path.vx * duration, path.vy * duration, 0.0)),
        ),
        Shape(
            "desired",
            1,
            SPHERE,
            (0.4, 0.4, 0.4),
            REFERENCE_COLOR,
            position=(path.vx * t, path.vy * t, 0.0),
        ),
        Shape(
            "label",
            0,
            TEXT_VIEW_FACING,
            (0.0, 0.0, 0.5),
            TEXT_COLOR,
            position=(x, y, 1.5),
            text=f"t = {t:.2f} s   psi = {psi:+.3f} rad",
        ),
    ]
    if trace is not None and with_trace and len(trace.points) >= 2:
        shapes.append(
            Shape("path", 0, LINE_STRIP, (0.06, 0.0, 0.0), PATH_COLOR, points=tuple(trace.points))
        )
    return shapes


# --------------------------------------------------------------------------- messages


def fill_marker(
    msg: Any, shape: Shape, k: int, dt_ns: int, frame: str, point: Callable[..., Any]
) -> None:
    """Write ``shape`` into a ``visualization_msgs/Marker`` stamped with sample ``k``.

    ``point`` makes a ``geometry_msgs/Point`` (``point(x=, y=, z=)``).
    """
    fill_stamp(msg.header.stamp, k, dt_ns)
    msg.header.frame_id = frame
    msg.ns = shape.ns
    msg.id = shape.id
    msg.type = shape.kind
    msg.action = ADD
    pos, ori = msg.pose.position, msg.pose.orientation
    pos.x, pos.y, pos.z = shape.position
    ori.x, ori.y, ori.z, ori.w = shape.orientation
    msg.scale.x, msg.scale.y, msg.scale.z = shape.scale
    msg.color.r, msg.color.g, msg.color.b, msg.color.a = shape.color
    msg.points = [point(x=px, y=py, z=pz) for px, py, pz in shape.points]
    msg.text = shape.text


def fill_marker_array(
    msg: Any,
    shapes: Sequence[Shape],
    k: int,
    dt_ns: int,
    frame: str,
    marker: Callable[[], Any],
    point: Callable[..., Any],
) -> None:
    """Write ``shapes`` into a ``visualization_msgs/MarkerArray`` (one marker each).

    ``marker`` makes a default ``visualization_msgs/Marker`` (the rclpy class).
    """
    out = []
    for shape in shapes:
        m = marker()
        fill_marker(m, shape, k, dt_ns, frame, point)
        out.append(m)
    msg.markers = out


__all__ = [
    "ADD",
    "ARROW",
    "CYLINDER",
    "DEFAULT_RATE",
    "LINE_STRIP",
    "PATH_POINTS",
    "PathTrace",
    "SPHERE",
    "Shape",
    "TEXT_VIEW_FACING",
    "arm_point",
    "fill_marker",
    "fill_marker_array",
    "fjm_shapes",
    "marker_stride",
    "pivot",
    "usv_shapes",
]
