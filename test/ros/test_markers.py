"""The plant's ``visualization/markers``: pure geometry, message filling, and recorded bags.

The geometry is checked against the angles and poses it must show, recovered from the
shapes with independent formulas (the SPEC's x3d written out here); the bags of
``ums-control run`` are checked frame by frame against the recorded ground truth.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest
from _demo_bags import demo_bag, duration
from _repo import REPO

from ums_control import interface as itf
from ums_control import markers as mk
from ums_control.core.fjm import FJMParams
from ums_control.core.usv import LinePath

ros = pytest.mark.skipif(
    importlib.util.find_spec("rclpy") is None, reason="rclpy is not importable (no ROS 2 Jazzy)"
)


def _x3d(t: float) -> float:
    """docs/design.md §1.1, written out independently of the core."""
    return 0.5 * math.sin(t) + math.sin(0.5 * t)


def _by_key(shapes: list[mk.Shape]) -> dict[tuple[str, int], mk.Shape]:
    out = {(s.ns, s.id): s for s in shapes}
    assert len(out) == len(shapes), "duplicated (ns, id)"
    return out


def _arm_angle(a: tuple[float, float, float], b: tuple[float, float, float]) -> float:
    """Angle from the downward vertical of the segment a→b in the x-z plane (q > 0 → +x)."""
    assert a[1] == pytest.approx(b[1])  # in a plane normal to the pivot axis y
    return math.atan2(b[0] - a[0], -(b[2] - a[2]))


def _rotate(q: tuple[float, float, float, float], v: tuple[float, float, float]) -> list[float]:
    x, y, z, w = q
    r = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    return [sum(r[i][j] * v[j] for j in range(3)) for i in range(3)]


# --------------------------------------------------------------------------- pure geometry


def test_marker_stride() -> None:
    assert mk.marker_stride(1000.0, 30.0) == 33
    assert mk.marker_stride(1000.0, 500.0) == 2
    assert mk.marker_stride(200.0, 30.0) == 7
    assert mk.marker_stride(1000.0, 0.0) == 0  # off
    for bad in (501.0, 1000.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError):
            mk.marker_stride(1000.0, bad)


@pytest.mark.parametrize(
    ("t", "state"),
    [(0.0, (0.0, 0.0, 0.0, 0.0)), (1.3, (0.9, -2.0, 0.4, 1.0)), (7.7, (-2.5, 0.0, -1.2, 0.0))],
)
def test_fjm_shapes_show_link_reference_and_motor(t: float, state: tuple[float, ...]) -> None:
    p = FJMParams(L=0.7)
    s = _by_key(mk.fjm_shapes(t, state, p))
    q_m, q_l = state[0], state[2]
    pivot = mk.pivot(p)
    assert pivot[2] > 2 * p.L  # a hanging arm stays above the frame's origin
    link = s[("link", 0)]
    assert link.kind == mk.LINE_STRIP and link.points[0] == pivot
    assert _arm_angle(*link.points) == pytest.approx(q_l, abs=1e-12)
    assert math.dist(*link.points) == pytest.approx(2 * p.L)
    centroid = s[("link", 1)]
    assert centroid.kind == mk.SPHERE
    assert math.dist(pivot, centroid.position) == pytest.approx(p.L)  # Table 1: L to the centroid
    ref = s[("reference", 0)]
    assert _arm_angle(*ref.points) == pytest.approx(_x3d(t), abs=1e-12)
    assert ref.color[3] < 1.0  # drawn half transparent
    assert ref.points[0][1] > pivot[1]  # beside the link on the pivot axis (behind it)
    pointer = s[("motor", 1)]
    assert _arm_angle(*pointer.points) == pytest.approx(q_m, abs=1e-12)
    disc = s[("motor", 0)]
    assert disc.kind == mk.CYLINDER and disc.position[1] < pivot[1]
    axis = _rotate(disc.orientation, (0.0, 0.0, 1.0))  # the disc's axis is the pivot axis y
    assert axis == pytest.approx([0.0, -1.0, 0.0], abs=1e-12) or axis == pytest.approx(
        [0.0, 1.0, 0.0], abs=1e-12
    )
    assert f"t = {t:.2f} s" in s[("label", 0)].text


def test_usv_shapes_show_hull_line_and_path() -> None:
    path = LinePath(vx=1.0, vy=1.0)
    trace = mk.PathTrace()
    for x, y in ((2.0, 0.0), (2.5, 0.4), (3.1, 1.0)):
        trace.add(x, y)
    x, y, psi, t = 3.1, 1.0, 2.9, 4.2
    s = _by_key(mk.usv_shapes(t, (x, y, psi, 0.5, 0.0, 0.1), path, 30.0, trace))
    hull = s[("hull", 0)]
    assert hull.kind == mk.ARROW
    length = hull.scale[0]
    centre = (
        hull.position[0] + 0.5 * length * math.cos(psi),
        hull.position[1] + 0.5 * length * math.sin(psi),
    )
    assert centre == pytest.approx((x, y), abs=1e-12)  # the hull is centred on the pose
    assert itf.quaternion_yaw(*hull.orientation) == pytest.approx(psi, abs=1e-15)
    line = s[("desired", 0)]
    assert line.points == ((0.0, 0.0, 0.0), (30.0, 30.0, 0.0))  # x_d = y_d = t over [0, T]
    assert s[("desired", 1)].position == (t, t, 0.0)
    assert [p[:2] for p in s[("path", 0)].points] == [(2.0, 0.0), (2.5, 0.4), (3.1, 1.0)]
    without = _by_key(mk.usv_shapes(t, (x, y, psi, 0, 0, 0), path, 30.0, trace, with_trace=False))
    assert ("path", 0) not in without


def test_path_trace_is_bounded_and_keeps_the_whole_path() -> None:
    trace = mk.PathTrace(max_points=40)
    changed_at = []
    for f in range(5000):
        if trace.add(float(f), 2.0 * f):
            changed_at.append(f)
        assert len(trace.points) <= 40
    frames = [int(p[0]) for p in trace.points]
    assert frames[0] == 0  # the start of the path stays
    assert all(b - a == trace.stride for a, b in zip(frames, frames[1:]))  # evenly spaced
    assert 4999 - frames[-1] < trace.stride  # and up to date
    assert all(p[1] == 2.0 * p[0] for p in trace.points)
    assert trace.stride > 1 and len(changed_at) < 5000  # sent only when it changed
    with pytest.raises(ValueError):
        mk.PathTrace(max_points=3)


@ros
def test_fill_marker_array_with_rclpy_messages() -> None:
    from geometry_msgs.msg import Point
    from visualization_msgs.msg import Marker, MarkerArray

    shapes = mk.fjm_shapes(0.5, (0.1, 0.0, 0.2, 0.0), FJMParams())
    msg = MarkerArray()
    dt_ns = itf.period_ns(1000.0)
    mk.fill_marker_array(msg, shapes, 66, dt_ns, itf.FJM_MARKER_FRAME, Marker, Point)
    assert len(msg.markers) == len(shapes)
    for m, s in zip(msg.markers, shapes):
        assert (m.header.stamp.sec, m.header.stamp.nanosec) == (0, 66_000_000)
        assert m.header.frame_id == "base_link" and m.action == Marker.ADD
        assert (m.ns, m.id, m.type) == (s.ns, s.id, s.kind)
        assert [(p.x, p.y, p.z) for p in m.points] == list(s.points)
        assert (m.pose.position.x, m.pose.position.y, m.pose.position.z) == s.position
        assert (m.scale.x, m.scale.y, m.scale.z) == s.scale
        assert m.text == s.text
    kinds = {Marker.ARROW, Marker.SPHERE, Marker.CYLINDER, Marker.LINE_STRIP}
    assert {mk.ARROW, mk.SPHERE, mk.CYLINDER, mk.LINE_STRIP} == kinds
    assert mk.TEXT_VIEW_FACING == Marker.TEXT_VIEW_FACING


@ros
def test_markers_rate_parameter(tmp_path: Path, ros_domain_id: int) -> None:
    """``markers.rate`` from a parameter file (nested YAML); above rate/2 it is refused."""
    import rclpy
    from rclpy.parameter import Parameter

    from ums_control.config import ConfigError
    from ums_control.ros.plant_node import PlantNode

    f = tmp_path / "m.yaml"
    f.write_text("plant:\n  ros__parameters:\n    markers:\n      rate: 10.0\n")
    args = ["--ros-args", "--params-file", str(REPO / "config" / "fjm_pbsmo_pbhsmc.yaml")]
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    try:
        node = PlantNode(context=ctx, cli_args=[*args, "--params-file", str(f)])
        try:
            assert node.get_parameter("markers.rate").value == 10.0
            assert node._marker_stride == 100
        finally:
            node.destroy_node()
        with pytest.raises(ConfigError, match="markers.rate"):
            PlantNode(
                context=ctx,
                cli_args=args,
                parameter_overrides=[Parameter("markers.rate", value=600.0)],
            )
    finally:
        ctx.try_shutdown()


# --------------------------------------------------------------------------- recorded bags


def _by_stamp(bag: Path, topic: str) -> dict[int, object]:
    from ums_control.bag import read_messages

    out = {}
    for m in read_messages(bag, [topic]):
        msg = m.decode()
        st = msg.header.stamp
        out[st.sec * itf.NS_PER_S + st.nanosec] = msg
    return out


@ros
@pytest.mark.slow
def test_fjm_bag_markers_follow_the_ground_truth() -> None:
    from ums_control.bag import read_messages

    bag = demo_bag("fjm_pbsmo_pbhsmc")
    dt_ns = itf.period_ns(1000.0)
    stride = mk.marker_stride(1000.0, mk.DEFAULT_RATE)
    truth = _by_stamp(bag, "/joint_states/ground_truth")
    frames = list(read_messages(bag, ["/" + itf.TOPIC_MARKERS]))
    steps = round(duration("fjm_pbsmo_pbhsmc") * 1000)
    assert len(frames) == steps // stride + 1  # a display rate, never every sample
    p = FJMParams()
    for m in frames:
        msg = m.decode()
        st = msg.markers[0].header.stamp
        stamp = st.sec * itf.NS_PER_S + st.nanosec
        assert m.timestamp_ns == stamp and stamp % (stride * dt_ns) == 0  # sample-time frames
        assert {mk_.header.frame_id for mk_ in msg.markers} == {itf.FJM_MARKER_FRAME}
        gt = truth[stamp]
        q_m, q_l = gt.position[0], gt.position[1]
        arms = {(x.ns, x.id): [(pt.x, pt.y, pt.z) for pt in x.points] for x in msg.markers}
        # exactly the recorded link angle (same floats), the reference and the motor angle
        assert arms[("link", 0)][1] == mk.arm_point(mk.pivot(p), q_l, 2 * p.L)
        t = stamp / itf.NS_PER_S
        assert _arm_angle(*arms[("reference", 0)]) == pytest.approx(_x3d(t), abs=1e-12)
        assert _arm_angle(*arms[("motor", 1)]) == pytest.approx(q_m, abs=1e-12)


@ros
@pytest.mark.slow
def test_usv_bag_markers_follow_the_odometry() -> None:
    from ums_control.bag import read_messages

    bag = demo_bag("usv_pbhsmc")
    odom = _by_stamp(bag, "/odom")
    frames = [m.decode() for m in read_messages(bag, ["/" + itf.TOPIC_MARKERS])]
    stride = mk.marker_stride(1000.0, mk.DEFAULT_RATE)
    assert len(frames) == 1000 // stride + 1
    with_path = 0
    for msg in frames:
        by = {(x.ns, x.id): x for x in msg.markers}
        st = by[("hull", 0)].header.stamp
        o = odom[st.sec * itf.NS_PER_S + st.nanosec].pose.pose
        hull = by[("hull", 0)].pose
        psi = itf.quaternion_yaw(hull.orientation.x, hull.orientation.y, hull.orientation.z,
                                 hull.orientation.w)  # fmt: skip
        half = 0.5 * by[("hull", 0)].scale.x
        assert hull.position.x + half * math.cos(psi) == pytest.approx(o.position.x, abs=1e-9)
        assert hull.position.y + half * math.sin(psi) == pytest.approx(o.position.y, abs=1e-9)
        assert (hull.orientation.z, hull.orientation.w) == (o.orientation.z, o.orientation.w)
        if ("path", 0) in by:
            with_path += 1
            pts = by[("path", 0)].points
            assert (pts[0].x, pts[0].y) == (2.0, 0.0)  # the initial state s(0) = (2, 0, ...)
            assert (pts[-1].x, pts[-1].y) == (o.position.x, o.position.y)
    assert with_path == len(frames) - 1  # every frame but the first (a 1-point trace)
