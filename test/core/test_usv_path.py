"""The vessel's commanded path (core/usv_path.py, docs/design.md §1.4): the segment frame,
segment switching at the circle of acceptance, the hold before and after, the paper's line
in each segment's frame, and the offline run following a 3-waypoint path."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ums_control.config import load_scenario
from ums_control.core.simulate import simulate
from ums_control.core.usv import LinePath, USVControllerGains, USVParams, usv_control
from ums_control.core.usv_path import (
    PathCommand,
    PathFollower,
    PathSettings,
    Segment,
    check_waypoints,
    hold_control,
)

G, P = USVControllerGains(), USVParams()
DT = 1e-3


def test_segment_frame_rotates_and_translates_the_pose_only() -> None:
    """(R(−θ)(p − w_i), ψ − θ, u, v, r): the start at the origin, the end on the +x axis."""
    seg = Segment((1.0, 2.0), (4.0, 6.0))  # length 5, θ = atan2(4, 3)
    assert seg.length == pytest.approx(5.0) and seg.angle == pytest.approx(math.atan2(4, 3))
    s = (4.0, 6.0, 0.3, 0.7, -0.2, 0.05)
    out = seg.to_frame(s, seg.angle, 0.0)
    assert out[:2] == pytest.approx((5.0, 0.0), abs=1e-12)
    assert out[2] == pytest.approx(0.3 - seg.angle) and out[3:] == s[3:]
    left = seg.to_frame((1.0 - 0.8, 2.0 + 0.6, 0.0, 0, 0, 0), seg.angle, 0.0)  # 1 m to the left
    assert left[:2] == pytest.approx((0.0, 1.0), abs=1e-12)
    assert seg.along(4.0, 6.0) == pytest.approx(5.0)
    assert seg.point(2.5) == pytest.approx((2.5, 4.0))


def test_a_segment_along_x_is_the_paper_line_with_psi_d_zero() -> None:
    """On the segment (0,0)→(10,0) from t = 0, the follower's output is usv_control of the
    line ẋ_d = V, ẏ_d = 0 (Sec. 5.2 with ψ_d = 0) on the untransformed state."""
    f = PathFollower(PathSettings("path", 0.5, 1.0), DT)
    f.schedule(PathCommand(None, ((0.0, 0.0), (10.0, 0.0))))
    s = (0.0, 0.3, 0.1, 0.2, 0.0, 0.0)
    out = f.control(s, 0.0, G, P)
    assert out == usv_control(s, 0.0, G, P, LinePath(0.5, 0.0))
    s = (0.4, 0.25, 0.05, 0.45, 0.01, 0.0)
    assert f.control(s, 0.8, G, P) == usv_control(s, 0.8, G, P, LinePath(0.5, 0.0))


def test_the_desired_point_starts_at_the_vessel_projection() -> None:
    f = PathFollower(PathSettings("path", 2.0, 1.0), DT)
    f.schedule(PathCommand(1.0, ((0.0, 0.0), (0.0, 10.0))))  # along +y
    f.control((0.5, 3.0, 0.0, 0, 0, 0), 0.0, G, P)
    assert f.segment is None  # not yet due: holding
    f.control((0.5, 3.0, 0.0, 0, 0, 0), 1.0, G, P)
    assert f.segment == 0 and f.desired == pytest.approx((0.0, 3.0))
    f.control((0.5, 3.0, math.pi / 2, 0, 0, 0), 1.5, G, P)
    assert f.desired == pytest.approx((0.0, 4.0))


def test_segments_switch_inside_the_circle_of_acceptance_or_past_the_waypoint() -> None:
    f = PathFollower(PathSettings("path", 1.0, 0.5), DT)
    f.schedule(PathCommand(None, ((0.0, 0.0), (5.0, 0.0), (5.0, 5.0), (0.0, 5.0))))
    f.control((0.0, 0.0, 0.0, 0, 0, 0), 0.0, G, P)
    assert f.segment == 0
    f.control((4.4, 0.0, 0.0, 0, 0, 0), 0.1, G, P)  # 0.6 m from w1: not yet
    assert f.segment == 0
    f.control((4.6, 0.1, 0.0, 0, 0, 0), 0.2, G, P)  # 0.41 m: inside
    assert f.segment == 1
    f.control((6.5, 5.2, 1.5, 0, 0, 0), 0.3, G, P)  # 1.5 m off, but past w2 along the segment
    assert f.segment == 2
    f.control((0.2, 5.1, 3.1, 0, 0, 0), 0.4, G, P)  # the last waypoint: hold
    assert f.segment is None and f.desired == (0.2, 5.1)


def test_heading_frame_follows_an_unwrapped_heading() -> None:
    """θ is the segment's angle plus the multiple of 2π nearest ψ: ψ − θ stays small."""
    f = PathFollower(PathSettings("path", 1.0, 0.5), DT)
    f.schedule(PathCommand(None, ((0.0, 0.0), (-5.0, 0.0))))  # θ = π
    psi = -math.pi + 0.1 + 4 * math.pi  # the same heading, two turns on
    out = f.control((0.0, 0.0, psi, 0, 0, 0), 0.0, G, P)
    assert out.ze[2] == pytest.approx(0.1, abs=1e-9)


def test_hold_drives_surge_to_zero_and_the_heading_back() -> None:
    """Ṡ2 = −k4 S2 − k3 sat(S2/φ) with S2 = u; τr turns the vessel toward ψ_h."""
    s = (1.0, 2.0, 0.4, 0.8, 0.1, 0.0)
    out = hold_control(s, 0.3, G, P)
    assert out.S2 == 0.8 and out.tau_u < 0.0 and out.tau_r < 0.0
    u_dot = (P.m22 * 0.1 * 0.0 - P.d11 * 0.8 + out.tau_u) / P.m11
    assert u_dot == pytest.approx(-G.k4 * 0.8 - G.k3 * 1.0)
    assert hold_control((0, 0, 0.3, 0, 0, 0), 0.3, G, P)[:2] == (0.0, 0.0)  # at rest: nothing


def test_before_any_path_the_follower_holds_the_first_heading() -> None:
    f = PathFollower(PathSettings("path", 1.0, 0.5), DT)
    s0 = (3.0, -1.0, 0.7, 0.5, 0.0, 0.0)
    assert f.control(s0, 0.0, G, P) == hold_control(s0, 0.7, G, P)
    s1 = (3.1, -1.0, 0.6, 0.4, 0.0, 0.1)
    assert f.control(s1, 0.1, G, P) == hold_control(s1, 0.7, G, P)
    f.schedule(PathCommand(None, ()))  # a stop: hold the heading of now
    assert f.control(s1, 0.2, G, P) == hold_control(s1, 0.6, G, P)


def test_bad_paths_are_refused_and_the_current_one_kept() -> None:
    for bad, why in (
        ([(0.0, 0.0)], "two waypoints"),
        ([(0.0, 0.0), (0.0, 0.0)], "coincide"),
        ([(0.0, math.inf), (1.0, 0.0)], "not finite"),
    ):
        with pytest.raises(ValueError, match=why):
            check_waypoints(bad)
    f = PathFollower(PathSettings("path", 1.0, 0.5), DT)
    f.schedule(PathCommand(None, ((0.0, 0.0), (9.0, 0.0))))
    f.control((0.0, 0.0, 0.0, 0, 0, 0), 0.0, G, P)
    f.schedule(PathCommand(None, ((1.0, 1.0),)))
    f.control((0.1, 0.0, 0.0, 0, 0, 0), 0.1, G, P)
    assert f.segment == 0 and len(f.refusals) == 1 and "two waypoints" in f.refusals[0]
    with pytest.raises(ValueError, match="paper"):
        PathFollower(PathSettings("paper"), DT)


WAYPOINTS = ((0.0, 0.0), (30.0, 0.0), (60.0, 15.0))


def _distance_to_path(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    out = []
    for sg in (Segment(a, b) for a, b in zip(WAYPOINTS, WAYPOINTS[1:])):
        d = []
        for px, py in zip(x, y):
            q = sg.point(min(max(sg.along(px, py), 0.0), sg.length))
            d.append(math.hypot(px - q[0], py - q[1]))
        out.append(d)
    return np.min(np.array(out), axis=0)


def test_the_vessel_follows_a_three_waypoint_path_within_half_a_metre() -> None:
    """usv_pbhsmc's gains, a 26.6° turn at (30, 0), V = 1 m/s, R = 3 m, disturbance none,
    the vessel starting on the first segment at speed: within 0.5 m of the path from 10 s on
    (0.27 m measured), then held, still, near the last waypoint."""
    sf = load_scenario("usv_pbhsmc")
    scn = dataclasses.replace(
        sf.scenario,
        path_reference=PathSettings("path", 1.0, 3.0),
        initial_state=(0.0, 0.0, 0.0, 1.0, 0.0, 0.0),
    )
    r = simulate(scn, commands=[PathCommand(None, WAYPOINTS)], duration=75.0, disturbance="none")
    t = r["t"][::50]
    d = _distance_to_path(r["x"][::50], r["y"][::50])
    print(f"max distance to the path after 10 s: {d[t >= 10].max():.3f} m")
    assert d[t >= 10.0].max() <= 0.5
    end = (r["x"][-1], r["y"][-1])
    assert math.hypot(end[0] - 60.0, end[1] - 15.0) <= 3.0 + 1.0  # inside R, then coasted
    assert abs(r["surge"][-1]) < 1e-3  # zero surge
