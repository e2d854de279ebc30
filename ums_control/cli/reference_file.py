"""``simulate --reference FILE``: trajectories, setpoints or paths from YAML (docs/robots.md).

The file holds what a user would send the controller on its topics (docs/design.md §1.4),
with the times in simulated seconds, so that a lock-step run receiving the same messages
equals the offline run bit for bit::

    joint_names: [link]            # optional: positions are per joint, the unactuated picked
    trajectories:                  # each as a trajectory_msgs/JointTrajectory
      - stamp: 0.0                 # header.stamp [s]: time_from_start counts from it
        points:
          - {time_from_start: 2.0, positions: [0.3]}   # velocities, accelerations optional
          - {time_from_start: 4.0, positions: [0.3]}

A single trajectory may be written as top-level ``points`` (and ``stamp``, default 0).
Setpoints (std_msgs/Float64MultiArray on ``controller/setpoint``)::

    setpoints:
      - {time: 0.0, value: 0.3}    # [s], [rad]: from the first sample at or after time

The vessel's paths (nav_msgs/Path on ``controller/path``, waypoints in the ``odom`` frame)::

    paths:
      - stamp: 0.0                 # header.stamp [s]: from the first sample at or after it
        poses: [[0.0, 0.0], [30.0, 0.0], [60.0, 15.0]]   # (x, y) [m]; [] stops

A single path may be written as top-level ``poses`` (and ``stamp``, default 0).

Every error is one line naming the file and the entry (a :class:`ConfigError`, exit 2).

Imports: ``config``, ``core``, ``params``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from ..config import ConfigError
from ..core.commanded import Command, SetpointCommand, TrajectoryCommand
from ..core.trajectory import TrajectoryPoint
from ..core.usv_path import PathCommand, check_waypoints
from ..params import did_you_mean

__all__ = ["ReferenceFile", "load_path_reference", "load_reference"]

_TOP = ("joint_names", "trajectories", "points", "stamp", "setpoints")
_POINT = ("time_from_start", "positions", "velocities", "accelerations")


class ReferenceFile:
    """A loaded ``--reference`` file: its kind (``trajectory``, ``setpoint`` or ``path``) and
    commands."""

    def __init__(self, path: Path, kind: str, commands: tuple[Any, ...]) -> None:
        self.path = path
        self.kind = kind
        self.commands = commands


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where}: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f"{where}: must be finite, got {v}")
    return v


def _mapping(value: Any, keys: Sequence[str], where: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError(f"{where}: expected a mapping, got {type(value).__name__}")
    for k in value:
        if k not in keys:
            raise ConfigError(f"{where}: unknown key {k!r}{did_you_mean(str(k), keys)}")
    return value


def _list(value: Any, where: str) -> list[Any]:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or not value:
        raise ConfigError(f"{where}: expected a non-empty list")
    return list(value)


def _joint_value(entry: Mapping[str, Any], key: str, index: int, width: int, where: str) -> Any:
    if key not in entry:
        return None
    vals = _list(entry[key], f"{where}.{key}")
    if len(vals) != width:
        raise ConfigError(f"{where}.{key}: {len(vals)} values for {width} joints")
    return _number(vals[index], f"{where}.{key}[{index}]")


def _trajectory(body: Mapping[str, Any], index: int, width: int, where: str) -> TrajectoryCommand:
    stamp = _number(body.get("stamp", 0.0), f"{where}.stamp")
    if stamp < 0.0:
        raise ConfigError(f"{where}.stamp: must be >= 0 s, got {stamp:g}")
    points = []
    for i, raw in enumerate(_list(body.get("points"), f"{where}.points")):
        w = f"{where}.points[{i}]"
        pt = _mapping(raw, _POINT, w)
        if "time_from_start" not in pt or "positions" not in pt:
            raise ConfigError(f"{w}: needs time_from_start and positions")
        points.append(
            TrajectoryPoint(
                _number(pt["time_from_start"], f"{w}.time_from_start"),
                _joint_value(pt, "positions", index, width, w),
                _joint_value(pt, "velocities", index, width, w),
                _joint_value(pt, "accelerations", index, width, w),
            )
        )
    return TrajectoryCommand(stamp, tuple(points))


def _read(path: str | Path) -> tuple[Path, Any]:
    p = Path(path)
    try:
        return p, yaml.safe_load(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read: {exc.strerror}") from None
    except yaml.YAMLError:
        raise ConfigError(f"{p}: not valid YAML") from None


def _path(body: Mapping[str, Any], where: str) -> PathCommand:
    stamp = _number(body.get("stamp", 0.0), f"{where}.stamp")
    if stamp < 0.0:
        raise ConfigError(f"{where}.stamp: must be >= 0 s, got {stamp:g}")
    raw = body.get("poses")
    if isinstance(raw, (str, bytes)) or not isinstance(raw, Sequence):
        raise ConfigError(f"{where}.poses: expected a list of [x, y]")
    poses = []
    for i, pose in enumerate(raw):
        w = f"{where}.poses[{i}]"
        if isinstance(pose, (str, bytes)) or not isinstance(pose, Sequence) or len(pose) != 2:
            raise ConfigError(f"{w}: expected [x, y] [m]")
        poses.append((_number(pose[0], f"{w}[0]"), _number(pose[1], f"{w}[1]")))
    try:
        return PathCommand(stamp, check_waypoints(poses))
    except ValueError as exc:
        raise ConfigError(f"{where}.poses: {exc}") from None


def load_path_reference(path: str | Path) -> ReferenceFile:
    """Read a ``--reference`` file of the vessel's paths.

    Raises
    ------
    ConfigError
        Not readable, not YAML, an unknown key, a pose not [x, y], a value not finite, one
        waypoint, two that coincide.
    """
    p, raw = _read(path)
    src = str(p)
    joint = sorted(set(raw) & set(_TOP) - {"stamp"}) if isinstance(raw, Mapping) else []
    if joint:
        raise ConfigError(
            f"{src}: {joint[0]}: the vessel follows paths (paths or poses), not a joint's "
            "trajectories or setpoints (docs/robots.md)"
        )
    top = _mapping(raw, ("paths", "poses", "stamp"), src)
    if "paths" in top:
        if "poses" in top or "stamp" in top:
            raise ConfigError(f"{src}: give paths or poses, not both")
        bodies = _list(top["paths"], f"{src}: paths")
        cmds = tuple(
            _path(_mapping(b, ("stamp", "poses"), f"{src}: paths[{i}]"), f"{src}: paths[{i}]")
            for i, b in enumerate(bodies)
        )
    elif "poses" in top:
        cmds = (_path(top, src + ":"),)
    else:
        raise ConfigError(f"{src}: expected paths or poses (a vessel's path)")
    return ReferenceFile(p, "path", cmds)


def load_reference(path: str | Path, joint: str) -> ReferenceFile:
    """Read a ``--reference`` file for the unactuated joint named ``joint``.

    Raises
    ------
    ConfigError
        Not readable, not YAML, an unknown key, a missing or non-finite value, positions
        without the joint, trajectories and setpoints in one file.
    """
    p = Path(path)
    src = str(p)
    try:
        raw = yaml.safe_load(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"{src}: cannot read: {exc.strerror}") from None
    except yaml.YAMLError:
        raise ConfigError(f"{src}: not valid YAML") from None
    top = _mapping(raw, _TOP, src)
    if "setpoints" in top:
        if set(top) - {"setpoints"}:
            raise ConfigError(f"{src}: setpoints and trajectories in one file")
        cmds: list[Command] = []
        last = -math.inf
        for i, raw_sp in enumerate(_list(top["setpoints"], f"{src}: setpoints")):
            w = f"{src}: setpoints[{i}]"
            sp = _mapping(raw_sp, ("time", "value"), w)
            if "time" not in sp or "value" not in sp:
                raise ConfigError(f"{w}: needs time and value")
            t = _number(sp["time"], f"{w}.time")
            if t < last:
                raise ConfigError(f"{w}.time: {t:g} s is before the previous setpoint's")
            last = t
            cmds.append(SetpointCommand(t, _number(sp["value"], f"{w}.value")))
        return ReferenceFile(p, "setpoint", tuple(cmds))
    names = top.get("joint_names", [joint])
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ConfigError(f"{src}: joint_names: expected a list of names")
    if joint not in names:
        raise ConfigError(f"{src}: joint_names: {names} has no {joint!r} (the unactuated joint)")
    index, width = names.index(joint), len(names)
    if "trajectories" in top:
        if "points" in top or "stamp" in top:
            raise ConfigError(f"{src}: give trajectories or points, not both")
        bodies = _list(top["trajectories"], f"{src}: trajectories")
        trajs = [
            _trajectory(
                _mapping(b, ("stamp", "points"), f"{src}: trajectories[{i}]"),
                index,
                width,
                f"{src}: trajectories[{i}]",
            )
            for i, b in enumerate(bodies)
        ]
    elif "points" in top:
        trajs = [_trajectory(top, index, width, src + ":")]
    else:
        raise ConfigError(f"{src}: expected trajectories, points or setpoints")
    return ReferenceFile(p, "trajectory", tuple(trajs))
