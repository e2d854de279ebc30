"""Names of the ROS interface: topics, joints, frames, message types (docs/design.md §7).

Relative topic names (a node's namespace applies), the FJM's joint names, the frames
of the odometry and the markers, and the message type names each system records
(:data:`FJM_TOPICS`, :data:`USV_TOPICS`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Final

TOPIC_JOINT_STATES: Final = "joint_states"
"""FJM measurement y_k = (q_m, q_l), effort u_{k-1} (sensor_msgs/JointState)."""
TOPIC_GROUND_TRUTH: Final = "joint_states/ground_truth"
"""FJM full simulated state x_k (simulator only)."""
TOPIC_ESTIMATE: Final = "joint_states/estimate"
"""FJM observer output x̂_k: positions (x̂1, x̂3), velocities (x̂2, x̂4)."""
TOPIC_EFFORT_COMMANDS: Final = "effort_controller/commands"
"""FJM motor torque command u_k [N·m] (ros2_control forward-command convention)."""
TOPIC_ODOM: Final = "odom"
"""USV state (pose in ``odom``, twist u, v, r in ``base_link``); also the ground truth."""
TOPIC_CMD_WRENCH: Final = "cmd_wrench"
"""USV command: force.x = τu [N], torque.z = τr [N·m], stamped t_k."""
TOPIC_STATUS: Final = "controller/status"
"""Controller internals (sliding variables, errors, reference) for analysis."""
TOPIC_DIAGNOSTICS: Final = "/diagnostics"
"""Node health (absolute: shared by every system, as REP-107 tools expect)."""
TOPIC_CLOCK: Final = "/clock"
"""Simulated time published by the plant (absolute, as rclpy's time source expects)."""
TOPIC_MARKERS: Final = "visualization/markers"
"""What the plant looks like (visualization_msgs/MarkerArray) at a display rate, for
RViz and Foxglove (:mod:`ums_control.markers`)."""
TOPIC_SETPOINT: Final = "controller/setpoint"
"""A setpoint of the unactuated coordinate (std_msgs/Float64MultiArray, one value), through
the reference model from the next sample on (``reference_source: setpoint``)."""
TOPIC_JOINT_TRAJECTORY: Final = "controller/joint_trajectory"
"""A trajectory of the unactuated joint (trajectory_msgs/JointTrajectory), replacing the rest
of the current one (``reference_source: trajectory``; docs/design.md §1.4)."""
TOPIC_PATH: Final = "controller/path"
"""The vessel's waypoints (nav_msgs/Path in the ``odom`` frame), replacing the current path
(``reference_source: path``; docs/design.md §1.4)."""
TOPIC_RUN_DONE: Final = "plant/done"
"""Our plant's end of run: the stamp t_N of its last sample (builtin_interfaces/Time,
reliable, transient local); the controller's watchdog then knows that the inputs
stopped because the run ended, not because the plant failed."""

JOINT_MOTOR: Final = "motor"
JOINT_LINK: Final = "link"
JOINT_NAMES: Final = (JOINT_MOTOR, JOINT_LINK)
"""Joint order of every FJM JointState the nodes publish."""

ODOM_FRAME: Final = "odom"
BASE_FRAME: Final = "base_link"
FJM_MARKER_FRAME: Final = BASE_FRAME
"""Frame of the FJM markers: the manipulator's fixed base (REP-105 ``base_link``)."""
USV_MARKER_FRAME: Final = ODOM_FRAME
"""Frame of the USV markers: the world-fixed ``odom`` frame the odometry pose is in."""

MSG_JOINT_STATE: Final = "sensor_msgs/msg/JointState"
MSG_FLOAT64_MULTI_ARRAY: Final = "std_msgs/msg/Float64MultiArray"
MSG_ODOMETRY: Final = "nav_msgs/msg/Odometry"
MSG_WRENCH_STAMPED: Final = "geometry_msgs/msg/WrenchStamped"
MSG_DIAGNOSTIC_ARRAY: Final = "diagnostic_msgs/msg/DiagnosticArray"
MSG_CLOCK: Final = "rosgraph_msgs/msg/Clock"
MSG_MARKER_ARRAY: Final = "visualization_msgs/msg/MarkerArray"
MSG_TIME: Final = "builtin_interfaces/msg/Time"
MSG_JOINT_TRAJECTORY: Final = "trajectory_msgs/msg/JointTrajectory"
MSG_PATH: Final = "nav_msgs/msg/Path"

FJM_TOPICS: Final[Mapping[str, str]] = {
    TOPIC_JOINT_STATES: MSG_JOINT_STATE,
    TOPIC_GROUND_TRUTH: MSG_JOINT_STATE,
    TOPIC_ESTIMATE: MSG_JOINT_STATE,
    TOPIC_EFFORT_COMMANDS: MSG_FLOAT64_MULTI_ARRAY,
    TOPIC_STATUS: MSG_FLOAT64_MULTI_ARRAY,
    TOPIC_DIAGNOSTICS: MSG_DIAGNOSTIC_ARRAY,
    TOPIC_CLOCK: MSG_CLOCK,
    TOPIC_MARKERS: MSG_MARKER_ARRAY,
    TOPIC_SETPOINT: MSG_FLOAT64_MULTI_ARRAY,
    TOPIC_JOINT_TRAJECTORY: MSG_JOINT_TRAJECTORY,
}
"""Every recorded topic of an FJM system and its message type (not :data:`TOPIC_RUN_DONE`)."""
USV_TOPICS: Final[Mapping[str, str]] = {
    TOPIC_ODOM: MSG_ODOMETRY,
    TOPIC_CMD_WRENCH: MSG_WRENCH_STAMPED,
    TOPIC_STATUS: MSG_FLOAT64_MULTI_ARRAY,
    TOPIC_DIAGNOSTICS: MSG_DIAGNOSTIC_ARRAY,
    TOPIC_CLOCK: MSG_CLOCK,
    TOPIC_MARKERS: MSG_MARKER_ARRAY,
    TOPIC_PATH: MSG_PATH,
}
"""Every recorded topic of a USV system and its message type (not :data:`TOPIC_RUN_DONE`)."""
