"""The nodes' own rows of the parameter table (docs/design.md §6, §7; docs/parameters.md).

Parameters no scenario file carries (:attr:`ParamSpec.scenario` False): every loop
node's QoS depth, executor and diagnostics; the plant's start-up handshake and
markers; the observer's and controller's measured-input handling (docs/design.md
§7.1) and lifecycle; the recorder's bag. Their values are in ``NodeConfig.ros``
(the recorder reads them itself). An empty ``models`` means every model.
"""

from __future__ import annotations

from .. import markers
from .spec import ParamSpec

__all__ = [
    "DEFAULT_INPUT_RELIABILITY",
    "EFFORT_SOURCES",
    "EXECUTORS",
    "INPUT_RELIABILITIES",
    "NODE_ROWS",
    "TAKE_MODES",
]

EXECUTORS: tuple[str, ...] = ("single", "events")
"""Values of ``executor``."""
INPUT_RELIABILITIES: tuple[str, ...] = ("reliable", "best_effort")
"""Values of ``input_reliability``: the names of rclpy's ``ReliabilityPolicy`` in lower case."""
DEFAULT_INPUT_RELIABILITY = INPUT_RELIABILITIES[0]
"""``input_reliability`` of a node that has no such parameter (plant, recorder)."""
EFFORT_SOURCES: tuple[str, ...] = ("auto", "joint_states", "command")
"""Values of the observer's ``effort_source``."""
TAKE_MODES: tuple[str, ...] = ("drain", "executor")
"""Values of the recorder's ``take``."""

_ALL = ("plant", "observer", "controller")
_INPUT = ("observer", "controller")
_LIFECYCLE = ("observer", "controller")
_REC = ("recorder",)


def _node(name: str, kind: str, default: object, description: str, nodes: tuple[str, ...],
          *, read_only: bool = True, **kw: object) -> ParamSpec:  # fmt: skip
    """A loop node's own row: read-only unless said, bounds as rclpy ranges."""
    return ParamSpec(
        name, kind, default, description, (), nodes,  # type: ignore[arg-type]
        read_only=read_only, scenario=False, ros_range=True, **kw,  # type: ignore[arg-type]
    )  # fmt: skip


def _rec(name: str, kind: str, default: object, description: str, **kw: object) -> ParamSpec:
    """A recorder row: read-only (read once at start-up), bounds checked by the table."""
    return ParamSpec(
        name, kind, default, description, (), _REC,  # type: ignore[arg-type]
        read_only=True, scenario=False, **kw,  # type: ignore[arg-type]
    )  # fmt: skip


NODE_ROWS: tuple[ParamSpec, ...] = (
    # every loop node
    _node("allow_defaults", "bool", False,
          "start although no section of a --params-file applies to this node (the "
          "schema defaults, on purpose); otherwise such a node refuses to start", _ALL),
    _node("qos_depth", "int", 1000,
          "depth of the reliable keep-last QoS of the loop topics (publisher history: a "
          "recorder may lag this many samples without losing one)", _ALL, minimum=1),
    _node("executor", "str", "events",
          "executor of the standalone process: events (rclpy.experimental.EventsExecutor, "
          "~3-5x the lock-step throughput) | single (SingleThreadedExecutor); default "
          "$UMS_EXECUTOR or events", _ALL, choices=EXECUTORS),
    _node("diagnostics_period", "float", 1.0, "period of the /diagnostics status [s]", _ALL,
          minimum=0.0),
    _node("realtime_priority", "int", 0,
          "SCHED_FIFO priority (1-99) of every thread of the node's process, as "
          "ros2_control_node's thread_priority; 0 keeps the default scheduler. Needs "
          "CAP_SYS_NICE or an rtprio limit: a refused request warns and runs on", _ALL,
          minimum=0, maximum=99),
    # plant
    _node("exit_on_done", "bool", False,
          "exit the process once the last sample N = duration/dt is published and its "
          "command received (otherwise idle)", ("plant",), read_only=False),
    _node("wait_for", "str_array", ["auto"],
          "start conditions before sample 0: 'auto' (the loop is connected) and/or "
          "'topic:min_subscribers[:min_publishers]'", ("plant",)),
    _node("wait_timeout", "float", 30.0,
          "start anyway (with a warning) after this long waiting for wait_for [s]; "
          "0 waits forever", ("plant",), minimum=0.0),
    _node("wait_settle", "float", 0.25,
          "delay between the start conditions being met and sample 0 [s]", ("plant",),
          minimum=0.0),
    _node("lockstep_resend", "float", 3.0,
          "lockstep: re-publish sample 0 when its command has not come for this long [s] "
          "(startup handshake); 0 disables", ("plant",), minimum=0.0),
    _node("realtime_clock", "bool", False,
          "realtime: also publish /clock with the sample time t_k (the nodes run on wall "
          "time there; off saves one publication per sample)", ("plant",), read_only=False),
    _node("markers.rate", "float", markers.DEFAULT_RATE,
          "display rate of visualization/markers [Hz], counted in samples (a frame every "
          "round(rate / markers.rate) samples); at most rate/2; 0 turns the markers off",
          ("plant",), minimum=0.0),
    # every node that takes a measured input (docs/design.md §7.1)
    _node("joint_names", "str_array", ["motor", "link"],
          "FJM: names of the (motor, link) joints in joint_states and the estimate; other "
          "joints in joint_states are ignored", _INPUT, length=2, unique=True),
    _node("time_origin", "float", -1.0,
          "time origin t0 of the input stamps [s]: the reference (and the PBSMO's r(t)) "
          "is evaluated at t - t0; < 0 takes the stamp of the first accepted sample "
          "(0 with our plant)", _INPUT),
    _node("max_gap", "float", 1.0,
          "longest interval between accepted input stamps that is integrated through "
          "[s]; a longer pause re-initialises the observer from the measurement", _INPUT,
          read_only=False, minimum=1e-6),
    _node("wait_subscribers", "str_array", [""],
          "'topic:n' entries: before its first loop output the node waits (at most "
          "5 s, then warns) until its publisher of each topic has matched n "
          "subscriptions, so that a reader the graph already shows (a recorder) gets "
          "sample 0; the launcher sets them from the node table; empty: no wait", _INPUT),
    _node("input_reliability", "str", DEFAULT_INPUT_RELIABILITY,
          "QoS reliability of the measured-input subscription (observer: joint_states; "
          "controller: the estimate, or the vessel's odom): reliable matches reliable "
          "publishers only (our plant, ros2_control's joint_state_broadcaster); "
          "best_effort also matches a best-effort one (a sensor-data QoS driver or "
          "simulator bridge), and then a lost sample is a gap (docs/design.md §7.1)",
          _INPUT, choices=INPUT_RELIABILITIES),
    _node("max_stamp_lead", "float", 10.0,
          "a first stamp, or one after a pause longer than max_gap, more than this ahead "
          "of the node's clock is rejected (a far-future stamp must not take the stream "
          "over) [s]; 0 disables", _INPUT, read_only=False, minimum=0.0),
    # observer
    _node("effort_source", "str", "auto",
          "effort u the observer integrates: joint_states (the motor's effort field: our "
          "plant's applied torque, or a torque sensor), command (the last command on "
          "effort_controller/commands, for robots without an effort field), auto (the "
          "effort field if the first sample has a finite one, else the command)",
          ("observer",), choices=EFFORT_SOURCES),
    # the lifecycle (managed) nodes
    _node("autostart", "bool", True,
          "lifecycle: configure and activate at start-up; false leaves the node "
          "unconfigured for `ros2 lifecycle set <node> configure`, then `activate`",
          _LIFECYCLE),
    # recorder
    _rec("executor", "str", "events",
         "executor of the recorder process: events | single; default $UMS_EXECUTOR if "
         "one of those, else events", choices=EXECUTORS),
    _rec("parameters_file", "str", "", "the run's scenario file (its parameters go into the bag)"),
    _rec("overrides", "str", "",
         "YAML mapping of node section -> {name: value} applied over parameters_file"),
    _rec("parameters_yaml", "str", "",
         "the run's full parameter set as YAML (instead of parameters_file)"),
    _rec("run_info", "str", "", "YAML mapping merged into the bag's run metadata"),
    _rec("bag", "str", "", "bag directory; empty: ums_<scenario>_<YYYYmmdd-HHMMSS>"),
    _rec("status_file", "str", "",
         "file the recorder writes its state and message counts to; empty: none"),
    _rec("qos_depth", "int", 10000,
         "depth of the reliable keep-last QoS of its subscriptions (samples it may lag)",
         minimum=1),
    _rec("flush_period", "float", 1.0,
         "period of the bag's flush to disk [s] (a SIGKILL loses at most that much); "
         "<= 0: no periodic flush"),
    _rec("status_period", "float", 0.2,
         "period of the status_file rewrite (per-topic counts) [s]; <= 0: none"),
    _rec("drain_quiet", "float", 0.3,
         "on a stop: close once no message came for this long [s]"),
    _rec("drain_timeout", "float", 5.0, "on a stop: close after this long at most [s]"),
    _rec("ready_when", "str_array", [""],
         "'topic:min_publishers' entries over the model's expected publishers before "
         "recording starts; empty: the defaults"),
    _rec("take", "str", "drain",
         "how messages are taken: drain (its own loop over the subscriptions) | executor "
         "(the executor's callbacks)", choices=TAKE_MODES),
    _rec("take_period", "float", 0.005, "period of the drain loop [s]", positive=True),
)  # fmt: skip
"""Every node-only parameter, in the order of docs/parameters.md."""
