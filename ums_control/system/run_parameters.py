"""The parameter file of one run (docs/parameters.md): the scenario file with the run's values.

:func:`run_overrides` (mode, duration, disturbance, seed), :func:`apply_overrides`
(``{section: {key: value}}`` merged into a file's sections) and
:func:`run_parameter_file`: every node's section keyed ``/**/<node>``, plus the run's
ROS-only parameters (``use_sim_time``, the plant's ``exit_on_done`` and ``wait_for``,
the loop's ``qos_depth``, the recorder's section). No rclpy import here.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import yaml

if TYPE_CHECKING:
    pass

from .roles import MODES, _roles, node_wait_subscribers, plant_wait_for

LOOP_QOS_DEPTH = 5000
"""``qos_depth`` of the plant, observer and controller in a run (the node default is 1000).

The writers' reliable keep-last history is what a late reader can still get back:
the lock-step loop waits for its own nodes, not for the recorder, so a recorder that
falls behind by more than this many samples loses them for good. Measured (lock-step
at ~900 samples/s, recorder stopped with SIGSTOP for 2 s): depth 1000 lost ~940
samples per topic, 5000 nothing. The history only grows while a reader lags, so the
loop's RSS and numbers do not change (one message in flight)."""
SETTLE_WITH_RECORDER = 0.0
"""The plant's ``wait_settle`` [s] in a recorded run (the node default is 0.25 s).

The settle is a margin for matches the plant cannot see. In a recorded run there are
none left: the plant counts its own writers' and reader's matches, the recorder says
``ready`` only once its readers matched every publisher, and the observer and
controller hold their first output until their own writers matched every reader
(``wait_subscribers``). A scenario's ``wait_settle`` wins."""
RECORDER_EXECUTOR = "events"
"""Executor of the recorder. Its subscriptions are not spun by the executor but
drained by a 5 ms timer (``take: drain``, :mod:`ums_control.ros.recorder_node`), so
the executor only runs timers. With the SingleThreadedExecutor the recorder still
used ~76 % of a core at 1 kHz real time, most of it (py-spy, one hand-run trial)
rebuilding the wait set; with the EventsExecutor ~13-23 % (the ``CPU recorder`` rows
of ``ums-control benchmark``). Before the drain, the EventsExecutor dispatching one
callback per message fell behind and lost samples."""


def run_overrides(
    *,
    mode: str | None = None,
    duration: float | None = None,
    disturbance: str | None = None,
    seed: int | None = None,
) -> dict[str, Any]:
    """The plant-section overrides of a run (only the ones given)."""
    out: dict[str, Any] = {}
    if mode is not None:
        if mode not in MODES:
            raise ValueError(f"mode {mode!r} is not one of {', '.join(MODES)}")
        out["mode"] = mode
    if duration is not None:
        out["duration"] = float(duration)
    if disturbance is not None:
        out["disturbance"] = str(disturbance)
    if seed is not None:
        out["seed"] = int(seed)
    return out


def _section_name(key: Any) -> str:
    name = str(key)
    return "common" if name == "/**" else name.removeprefix("/**/").lstrip("/")


def apply_overrides(
    raw: Mapping[str, Any], overrides: Mapping[str, Mapping[str, Any]]
) -> dict[str, Any]:
    """A scenario file's content with ``{section: {key: value}}`` merged into its sections.

    Section keys are normalised (``/**/plant``, ``/plant`` → ``plant``; ``/**`` stays).
    """
    out: dict[str, Any] = {}
    for key, body in raw.items():
        name = _section_name(key)
        params = (
            dict((body or {}).get("ros__parameters") or {}) if isinstance(body, Mapping) else {}
        )
        k = "/**" if name == "common" else name
        out.setdefault(k, {"ros__parameters": {}})["ros__parameters"].update(params)
    for section, values in overrides.items():
        k = "/**" if section == "common" else section
        out.setdefault(k, {"ros__parameters": {}})["ros__parameters"].update(dict(values))
    return out


def run_parameter_file(
    raw: Mapping[str, Any],
    *,
    mode: str,
    plant_overrides: Mapping[str, Any] | None = None,
    recorder_parameters: Mapping[str, Any] | None = None,
    exit_on_done: bool = True,
    recorder: bool = True,
    fuse: bool = False,
) -> dict[str, Any]:
    """The parameter file of one run, given to every node (``--params-file``).

    The scenario file's sections with the run's plant overrides merged in, the
    node sections keyed ``/**/<node>`` so they also apply under a namespace (a
    plain ``plant:`` key only matches the node ``/plant``), plus the ROS-only
    parameters of the run: ``use_sim_time`` in lock-step, the plant's
    ``exit_on_done`` and ``wait_for`` (:func:`plant_wait_for`), and a
    ``/**/recorder`` section; the loop nodes get ``qos_depth`` :data:`LOOP_QOS_DEPTH`
    unless the scenario sets one. Values live in the file, not in ``-p`` arguments:
    rcl gives a node's own section precedence over ``-p`` (which is ``/**``).

    Parameters
    ----------
    raw : mapping
        The scenario file's YAML content (``ScenarioFile.raw``).
    mode : {"lockstep", "realtime"}
    plant_overrides : mapping, optional
        :func:`run_overrides` (``mode`` is added).
    recorder_parameters : mapping, optional
        The recorder's section (``parameters_yaml``, ``bag``, ``status_file``, ...).
    exit_on_done, recorder, fuse : bool
        See :func:`system_nodes` (``fuse``: the ``wait_for`` and ``wait_subscribers`` of
        a fused run, whose controller does not subscribe the estimate).
    """
    if mode not in MODES:
        raise ValueError(f"mode {mode!r} is not one of {', '.join(MODES)}")
    merged = apply_overrides(raw, {"plant": {**dict(plant_overrides or {}), "mode": mode}})
    common = merged.get("/**", {"ros__parameters": {}})["ros__parameters"]
    model = str(common.get("model", ""))
    for sec in ("plant", "observer", "controller"):
        model = str(merged.get(sec, {}).get("ros__parameters", {}).get("model", model))
    doc: dict[str, Any] = {"/**": {"ros__parameters": dict(common)}}
    for role in _roles(model):
        params = dict(merged.get(role.name, {}).get("ros__parameters", {}))
        if role.name == "recorder":
            if not recorder:
                continue
            params.update(dict(recorder_parameters or {}))
        else:
            params["use_sim_time"] = mode == "lockstep"
            params.setdefault("qos_depth", LOOP_QOS_DEPTH)
            if role.name == "plant":
                params["exit_on_done"] = bool(exit_on_done)
                params["wait_for"] = plant_wait_for(model, mode, recorder, fuse)
                if recorder:
                    params.setdefault("wait_settle", SETTLE_WITH_RECORDER)
            elif recorder:
                params["wait_subscribers"] = node_wait_subscribers(model, role.name, fuse)
        doc[f"/**/{role.name}"] = {"ros__parameters": params}
    return doc


_ROS_BOOLEAN_WORDS = re.compile(
    r"y|Y|yes|Yes|YES|n|N|no|No|NO|true|True|TRUE|false|False|FALSE|on|On|ON|off|Off|OFF"
)
"""Strings ROS 2's parameter parser (YAML 1.1) reads as booleans when unquoted."""


class _RosDumper(yaml.SafeDumper):
    """``safe_dump`` that quotes the strings ROS 2 would read as booleans (``N``, ``y`` …):
    PyYAML quotes ``yes``/``on`` but writes ``N`` bare, and a node then reads the two-mass
    file's ``effort_unit: "N"`` as false."""


def _str(dumper: yaml.SafeDumper, text: str) -> yaml.ScalarNode:
    style = "'" if _ROS_BOOLEAN_WORDS.fullmatch(text) else None
    return dumper.represent_scalar("tag:yaml.org,2002:str", text, style=style)


_RosDumper.add_representer(str, _str)


def parameter_file_text(doc: Mapping[str, Any]) -> str:
    """YAML text of a :func:`run_parameter_file` document (strings a ROS 2 node would read as
    booleans quoted)."""
    return yaml.dump(dict(doc), Dumper=_RosDumper, sort_keys=False, allow_unicode=True)
