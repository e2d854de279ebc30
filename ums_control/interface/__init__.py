"""The ROS interface of ums_control in one place, without rclpy (docs/design.md §7).

Everything that names or shapes a message lives here, one module per concept:
:mod:`.names` (relative topic names, joint names, frames, message type names),
:mod:`.stamps` (sample stamps, :class:`StampTracker`), :mod:`.checks`
(:class:`MessageRejected`, the shared value checks), :mod:`.joint_messages` (the FJM's
``JointState``, effort command, setpoint, trajectory), :mod:`.vessel_messages` (the
USV's ``Odometry`` and ``WrenchStamped``), :mod:`.status` (the ``controller/status``
row). This package re-exports their public names (``from ums_control.interface import
...``). The nodes (:mod:`ums_control.ros`), the recorder and
the bag analysis all use this module, so a bag written by the nodes decodes exactly
as the nodes decoded it.

Conversions are *duck-typed*: they read and write the same field names on rclpy
messages (``sensor_msgs.msg.JointState()``) and on rosbags-decoded messages
(dataclasses of the Jazzy typestore), so this package imports neither.

* ``decode_*`` validate a message and return plain Python floats, or raise
  :class:`MessageRejected` with a one-line reason (NaN/Inf, wrong array length,
  missing/unknown/duplicated joint names, a stamp off the sample grid). Joint names
  in another order are mapped by name.
* ``fill_*`` write values into a message instance the caller owns (so the caller
  chooses the class: rclpy or rosbags).

Stamps: our plant stamps *sample times* (docs/design.md §7): sample k is stamped t_k = k·dt
with the stamp computed from integer nanoseconds, ``k * dt_ns``, never by
accumulating floats, so a bag maps back to sample indices exactly
(:func:`sample_index`). The float time the numerics use is ``k * dt`` with
``dt = 1 / rate``, exactly what the offline simulator uses (:func:`sample_time`).
A plant we did not write stamps with its own clock (docs/design.md §7.1): jittered, off the
grid, at another rate. :class:`StampTracker` classifies any stamp stream and maps a
stamp to the time the numerics use (:meth:`StampTracker.time_of`), which is
``k * dt`` again whenever the stamp lies on the grid of the time origin, so our
plant's runs stay bit-identical to the offline simulator.

Imports: no other layer; never ``rclpy``, ``rosbags``.
"""

from __future__ import annotations

from .checks import (
    MessageRejected,
)
from .joint_messages import (
    JointSample,
    Measurement,
    TrajectoryPointValues,
    decode_effort_command,
    decode_estimate,
    decode_estimate_disturbance,
    decode_ground_truth,
    decode_joint_sample,
    decode_joint_trajectory,
    decode_measurement,
    decode_setpoint,
    fill_effort_command,
    fill_estimate,
    fill_estimate_ns,
    fill_ground_truth,
    fill_measurement,
    joint_order,
)
from .names import (
    BASE_FRAME,
    FJM_MARKER_FRAME,
    FJM_TOPICS,
    JOINT_LINK,
    JOINT_MOTOR,
    JOINT_NAMES,
    MSG_CLOCK,
    MSG_DIAGNOSTIC_ARRAY,
    MSG_FLOAT64_MULTI_ARRAY,
    MSG_JOINT_STATE,
    MSG_JOINT_TRAJECTORY,
    MSG_MARKER_ARRAY,
    MSG_ODOMETRY,
    MSG_PATH,
    MSG_TIME,
    MSG_WRENCH_STAMPED,
    ODOM_FRAME,
    TOPIC_CLOCK,
    TOPIC_CMD_WRENCH,
    TOPIC_DIAGNOSTICS,
    TOPIC_EFFORT_COMMANDS,
    TOPIC_ESTIMATE,
    TOPIC_GROUND_TRUTH,
    TOPIC_JOINT_STATES,
    TOPIC_JOINT_TRAJECTORY,
    TOPIC_MARKERS,
    TOPIC_ODOM,
    TOPIC_PATH,
    TOPIC_RUN_DONE,
    TOPIC_SETPOINT,
    TOPIC_STATUS,
    USV_MARKER_FRAME,
    USV_TOPICS,
)
from .stamps import (
    NS_PER_S,
    RESYNC_AFTER,
    StampTracker,
    StampVerdict,
    fill_clock,
    fill_stamp,
    fill_stamp_ns,
    index_from_ns,
    period_ns,
    sample_index,
    sample_stamp,
    sample_time,
    stamp_to_ns,
)
from .status import (
    FJM_STATUS_FIELDS,
    USV_STATUS_FIELDS,
    decode_status,
    fill_status,
    fill_status_layout,
    fjm_status_values,
    status_label,
    usv_status_values,
)
from .vessel_messages import (
    USVSample,
    Wrench,
    decode_odometry,
    decode_wrench,
    fill_odometry,
    fill_wrench,
    fill_wrench_ns,
    quaternion_yaw,
    unwrap_angle,
    yaw_quaternion,
)

__all__ = [
    "BASE_FRAME",
    "FJM_STATUS_FIELDS",
    "FJM_MARKER_FRAME",
    "FJM_TOPICS",
    "JOINT_LINK",
    "JOINT_MOTOR",
    "JOINT_NAMES",
    "JointSample",
    "MSG_CLOCK",
    "MSG_DIAGNOSTIC_ARRAY",
    "MSG_FLOAT64_MULTI_ARRAY",
    "MSG_JOINT_STATE",
    "MSG_JOINT_TRAJECTORY",
    "MSG_PATH",
    "MSG_MARKER_ARRAY",
    "MSG_ODOMETRY",
    "MSG_TIME",
    "MSG_WRENCH_STAMPED",
    "Measurement",
    "MessageRejected",
    "NS_PER_S",
    "ODOM_FRAME",
    "RESYNC_AFTER",
    "StampTracker",
    "StampVerdict",
    "TrajectoryPointValues",
    "TOPIC_CLOCK",
    "TOPIC_CMD_WRENCH",
    "TOPIC_DIAGNOSTICS",
    "TOPIC_EFFORT_COMMANDS",
    "TOPIC_ESTIMATE",
    "TOPIC_GROUND_TRUTH",
    "TOPIC_JOINT_STATES",
    "TOPIC_JOINT_TRAJECTORY",
    "TOPIC_PATH",
    "TOPIC_MARKERS",
    "TOPIC_ODOM",
    "TOPIC_RUN_DONE",
    "TOPIC_SETPOINT",
    "TOPIC_STATUS",
    "USVSample",
    "USV_MARKER_FRAME",
    "USV_STATUS_FIELDS",
    "USV_TOPICS",
    "Wrench",
    "decode_effort_command",
    "decode_estimate",
    "decode_estimate_disturbance",
    "decode_ground_truth",
    "decode_joint_sample",
    "decode_joint_trajectory",
    "decode_measurement",
    "decode_odometry",
    "decode_setpoint",
    "decode_status",
    "decode_wrench",
    "fill_clock",
    "fill_effort_command",
    "fill_estimate",
    "fill_estimate_ns",
    "fill_ground_truth",
    "fill_measurement",
    "fill_odometry",
    "fill_stamp",
    "fill_stamp_ns",
    "fill_status",
    "fill_status_layout",
    "fill_wrench",
    "fill_wrench_ns",
    "fjm_status_values",
    "index_from_ns",
    "joint_order",
    "period_ns",
    "quaternion_yaw",
    "sample_index",
    "sample_stamp",
    "sample_time",
    "stamp_to_ns",
    "status_label",
    "unwrap_angle",
    "usv_status_values",
    "yaw_quaternion",
]
