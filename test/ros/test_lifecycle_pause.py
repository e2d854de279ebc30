"""A deliberate ``deactivate`` / ``activate`` is not an input gap (issue 23, item 5).

After ``ros2 lifecycle set /controller deactivate``, a pause of 9.3 s, and ``activate``,
the controller warned "no input for 9.3 s (more than max_gap)" and counted a gap; the
observer warned "no measurement for 9.3 s". A pause asked for is not a fault: the
first stamp after re-activation is a ``resume`` (:meth:`StampTracker.resume`), the
observer's estimate restarts from the measurement and both say so at INFO.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from _inprocess import ros_context
from _repo import REPO

from ums_control import interface as itf

DT_NS = 1_000_000
PAUSE_K = 9300  # 9.3 s at 1 kHz


def test_stamp_tracker_resume() -> None:
    """After resume(), the next stamp beyond max_gap is a 'resume' (once); else as before."""
    st = itf.StampTracker(DT_NS, 1e-3, max_gap_ns=100 * DT_NS)
    st.accept(0)
    assert st.check(PAUSE_K * DT_NS).kind == "gap"
    st.resume()
    v = st.check(PAUSE_K * DT_NS)
    assert (v.kind, v.interval_ns) == ("resume", PAUSE_K * DT_NS)
    assert st.check(DT_NS).kind == "next"  # a short pause is integrated through, as ever
    st.accept(PAUSE_K * DT_NS)
    assert st.check(2 * PAUSE_K * DT_NS).kind == "gap"  # accepted: the resume is used up
    assert st.origin_ns == 0  # the time origin stays: the reference does not restart
    st.resume()
    st.reset()
    st.accept(5)
    assert st.check(5 + PAUSE_K * DT_NS).kind == "gap"  # reset forgets the resume too


rclpy = pytest.importorskip("rclpy")

from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from ums_control.ros.controller_node import ControllerNode  # noqa: E402
from ums_control.ros.observer_node import ObserverNode  # noqa: E402

pytestmark = pytest.mark.ros


@pytest.fixture()
def ctx(ros_domain_id: int) -> Iterator[Any]:
    with ros_context(ros_domain_id) as c:
        yield c


def _args(scenario: str) -> list[str]:
    return ["--ros-args", "--params-file", str(REPO / "config" / f"{scenario}.yaml")]


def _pause(node: Any) -> None:
    assert node.trigger_deactivate() is not None and node.lifecycle_state() == "inactive"
    assert node.trigger_activate() is not None and node.lifecycle_state() == "active"


def test_controller_reactivated_after_a_pause_does_not_warn(
    ctx: Any, capfd: pytest.CaptureFixture[str]
) -> None:
    node = ControllerNode(context=ctx, cli_args=_args("usv_pbhsmc"))
    try:
        assert node.lifecycle_state() == "active"
        msg = Odometry()
        for k in range(3):
            itf.fill_odometry(msg, k, DT_NS, (2.0, 0.0, 0.0, 0.0, 0.0, 0.0))
            node._on_odom(msg)
        _pause(node)
        capfd.readouterr()
        itf.fill_odometry(msg, 2 + PAUSE_K, DT_NS, (2.0, 0.0, 0.0, 0.0, 0.0, 0.0))
        node._on_odom(msg)
        err = capfd.readouterr().err
        assert node.health.extra["gaps"] == 0, err
        assert "[WARN]" not in err and "more than max_gap" not in err, err
        assert "[INFO]" in err and "9.300 s" in err, err
        assert node.health.samples == 4  # the sample after the pause was answered
        itf.fill_odometry(msg, 3 + 2 * PAUSE_K, DT_NS, (2.0, 0.0, 0.0, 0.0, 0.0, 0.0))
        node._on_odom(msg)  # a gap while active is still one
        assert node.health.extra["gaps"] == 1
    finally:
        node.destroy_node()


def test_observer_reactivated_after_a_pause_restarts_quietly(
    ctx: Any, capfd: pytest.CaptureFixture[str]
) -> None:
    node = ObserverNode(context=ctx, cli_args=_args("fjm_pbsmo_pbhsmc"))
    try:
        msg = JointState()
        for k in range(3):
            itf.fill_measurement(msg, k, DT_NS, 0.01 * k, 0.02 * k, 0.5)
            node._on_sample(msg)
        _pause(node)
        capfd.readouterr()
        itf.fill_measurement(msg, 2 + PAUSE_K, DT_NS, 0.7, 0.4, 0.5)
        node._on_sample(msg)
        err = capfd.readouterr().err
        assert "[WARN]" not in err and "more than max_gap" not in err, err
        assert "[INFO]" in err and "restarts from the measurement" in err, err
        assert node.observer.estimate == (0.7, 0.0, 0.4, 0.0)  # re-initialised
        assert node.last_index == 2 + PAUSE_K  # on the grid of the same time origin
    finally:
        node.destroy_node()
