"""Launch a ums_control system (plant, observer for the FJM, controller, recorder).

For ROS 2 users with a full Jazzy install::

    ros2 launch ums_control ums_control.launch.py scenario:=fjm_pbsmo_pbhsmc mode:=lockstep
    ros2 launch ums_control ums_control.launch.py scenario:=usv_pbhsmc duration:=20 \\
        namespace:=boat1 bag:=/tmp/boat1_run record:=true

The nodes, their executables and their one parameter file come from
:func:`ums_control.system.prepare_run`, the table ``ums-control run`` starts its
processes from, so both start the same nodes with the same parameters. (This
environment has no ``launch_ros``; ``ums-control run`` adds ordered shutdown and a
private domain on top.) Arguments: ``scenario`` (name or YAML path), ``mode``
(``lockstep`` | ``realtime``; default: the scenario's), ``duration`` [s],
``disturbance``, ``seed``, ``namespace``, ``bag`` (recorder output directory),
``record`` (start the recorder, default true), ``executor`` (``events`` |
``single``).
"""

from __future__ import annotations

import os
import tempfile
from typing import Any

ARGUMENTS = {
    "scenario": ("fjm_pbsmo_pbhsmc", "scenario name in config/ or a path to a YAML file"),
    "mode": ("", "lockstep | realtime (default: the scenario's plant.mode)"),
    "duration": ("", "simulated time T [s] (default: the scenario's)"),
    "disturbance": ("", "none | nominal | uniform (default: the scenario's)"),
    "seed": ("", "seed of the uniform disturbance"),
    "namespace": ("", "namespace of every node"),
    "bag": ("", "bag directory of the recorder (default ums_<scenario>_<date-time>)"),
    "record": ("true", "start the recorder"),
    "executor": ("events", "executor of every node: events | single"),
}


def plan_from_arguments(values: dict[str, str], work_dir: str | None = None) -> Any:
    """The :class:`ums_control.system.RunPlan` of the launch arguments (no launch import)."""
    from ums_control.system import prepare_run

    def opt(key: str) -> str | None:
        v = str(values.get(key, ARGUMENTS[key][0])).strip()
        return v or None

    duration = opt("duration")
    seed = opt("seed")
    return prepare_run(
        str(opt("scenario")),
        work_dir or tempfile.mkdtemp(prefix="ums_launch_"),
        mode=opt("mode"),
        duration=float(duration) if duration is not None else None,
        disturbance=opt("disturbance"),
        seed=int(seed) if seed is not None else None,
        namespace=opt("namespace") or "",
        bag=opt("bag") or "",
        run_info={"launcher": "launch/ums_control.launch.py"},
        executor=opt("executor"),
        recorder=str(opt("record") or "true").lower() in ("1", "true", "yes", "on"),
    )


def node_table(values: dict[str, str] | None = None, work_dir: str | None = None) -> list[Any]:
    """The nodes this launch file starts, as plain data (for tests and tools)."""
    return list(plan_from_arguments(dict(values or {}), work_dir).node_table())


def generate_launch_description() -> Any:
    """The launch description: one ``launch_ros`` Node per entry of the node table."""
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    from launch import LaunchDescription

    def setup(context: Any) -> list[Any]:
        values = {k: LaunchConfiguration(k).perform(context) for k in ARGUMENTS}
        plan = plan_from_arguments(values)
        return [
            Node(
                package="ums_control",
                executable=n.executable,
                name=n.name,
                namespace=n.namespace or "",
                parameters=list(n.params_files),
                remappings=[tuple(r) for r in n.remappings],
                additional_env={k: v for k, v in n.env if k not in os.environ},
                output="screen",
                emulate_tty=True,
            )
            for n in plan.nodes
        ]

    args = [
        DeclareLaunchArgument(k, default_value=d, description=h) for k, (d, h) in ARGUMENTS.items()
    ]
    return LaunchDescription([*args, OpaqueFunction(function=setup)])
