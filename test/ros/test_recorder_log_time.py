"""The recorder's seams that need no ROS graph (docs/design.md §8).

Which log time each topic of every registered system gets
(:func:`~ums_control.ros.recorder_stamps.log_time_kind`), and how many publishers the
recorder waits for (:func:`~ums_control.ros.recorder_params.ready_counts`).
"""

from __future__ import annotations

import importlib.util

import pytest

from ums_control import interface as itf
from ums_control.config import ConfigError
from ums_control.ros.recorder_stamps import (
    KIND_COMMAND,
    KIND_MARKERS,
    KIND_OTHER,
    KIND_STAMPED,
    KIND_STATUS,
    log_time_kind,
)
from ums_control.systems import registered, system_for

STAMPED = {itf.MSG_JOINT_STATE, itf.MSG_ODOMETRY, itf.MSG_WRENCH_STAMPED, itf.MSG_CLOCK}


@pytest.mark.parametrize("model", registered())
def test_every_topic_of_a_system_gets_the_log_time_of_its_kind(model: str) -> None:
    """Stamped types by their stamp, the status row by t, the unstamped command by its
    row, markers by the first marker, the rest (diagnostics ...) by the latest time."""
    seen = set()
    for topic, msgtype in system_for(model).topics.items():
        kind = log_time_kind(topic, msgtype)
        seen.add(kind)
        if msgtype in STAMPED:
            assert kind == KIND_STAMPED, topic
        elif topic == itf.TOPIC_STATUS:
            assert kind == KIND_STATUS, topic
        elif topic == itf.TOPIC_EFFORT_COMMANDS:
            assert kind == KIND_COMMAND, topic
        elif msgtype == itf.MSG_MARKER_ARRAY:
            assert kind == KIND_MARKERS, topic
        else:
            assert kind == KIND_OTHER, topic
    assert KIND_STAMPED in seen and KIND_OTHER in seen  # /clock, /diagnostics


def test_log_time_kind_by_type_first_then_by_topic() -> None:
    """A stamped type wins over the topic name; a Float64MultiArray elsewhere is 'other'."""
    assert log_time_kind(itf.TOPIC_CLOCK, itf.MSG_CLOCK) == KIND_STAMPED
    assert log_time_kind(itf.TOPIC_CMD_WRENCH, itf.MSG_WRENCH_STAMPED) == KIND_STAMPED
    assert log_time_kind(itf.TOPIC_STATUS, itf.MSG_JOINT_STATE) == KIND_STAMPED
    assert log_time_kind(itf.TOPIC_STATUS, "std_msgs/msg/Float64MultiArray") == KIND_STATUS
    cmd = log_time_kind(itf.TOPIC_EFFORT_COMMANDS, "std_msgs/msg/Float64MultiArray")
    assert cmd == KIND_COMMAND
    assert log_time_kind("visualization/markers", itf.MSG_MARKER_ARRAY) == KIND_MARKERS
    assert log_time_kind("other", "std_msgs/msg/Float64MultiArray") == KIND_OTHER
    assert len({KIND_STAMPED, KIND_STATUS, KIND_COMMAND, KIND_MARKERS, KIND_OTHER}) == 5


@pytest.mark.skipif(importlib.util.find_spec("rclpy") is None, reason="rclpy not installed")
def test_ready_when_entries_override_the_node_table_counts() -> None:
    from ums_control.ros.recorder_params import ready_counts

    expected = {"odom": 1, "cmd_wrench": 1}
    assert ready_counts(expected, []) == expected
    got = ready_counts(expected, ["cmd_wrench:0", "/ns/extra:2", "a:b:3"])
    assert got == {"odom": 1, "cmd_wrench": 0, "/ns/extra": 2, "a:b": 3}
    assert expected == {"odom": 1, "cmd_wrench": 1}  # not changed in place
    with pytest.raises(ConfigError, match=r"^recorder: ready_when: 'odom:x' is not "):
        ready_counts(expected, ["odom:x"])
