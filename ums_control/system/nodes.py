"""The node table of a ums_control system, shared by the launcher and the launch file.

One place says which nodes a model has, which executable runs each, which topics
each publishes and subscribes, and which parameters each gets on top of the
scenario file. :mod:`ums_control.system.launcher` turns the table into processes
(``python -m <module> --ros-args ...``) and ``launch/ums_control.launch.py`` into
``launch_ros`` ``Node`` actions, so the two start the same nodes with the same
parameters. No rclpy import here.

Parameters of a node come from, in order (later wins):

1. the scenario file (``--params-file``: its ``/**`` section and the node's own);
2. the run's overrides (mode, duration, ...), the lock-step handshake of the plant
   and the recorder's settings.

Both go into one generated parameter file per run (:func:`run_parameter_file`),
given to every node.
The table is :mod:`.roles`, the parameter file :mod:`.run_parameters`, the Fast DDS
settings :mod:`.dds`; this module plans a run from them (:func:`prepare_run`) and
names them all (importable from here).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

if TYPE_CHECKING:
    from ..config import ScenarioFile

from .dds import (
    DISCOVERY_ANNOUNCEMENTS,
    DISCOVERY_ENV_VAR,
    DISCOVERY_PROFILE_NAME,
    DISCOVERY_PROFILE_XML,
    PARTICIPANT_LEASE,
    RECORDER_ENV,
    WRITER_HEARTBEAT,
)
from .roles import (
    COMPOSE_MODULE,
    FUSE_ARGUMENT,
    FUSE_MODULE,
    MODES,
    PACKAGE,
    READY_TOPIC,
    READY_TYPE,
    NodeLaunch,
    NodeRole,
    expected_publishers,
    fusable,
    node_names,
    node_roles,
    node_wait_subscribers,
    normalize_namespace,
    plant_wait_for,
    system_nodes,
)
from .run_parameters import (
    LOOP_QOS_DEPTH,
    RECORDER_EXECUTOR,
    SETTLE_WITH_RECORDER,
    apply_overrides,
    parameter_file_text,
    run_overrides,
    run_parameter_file,
)


@dataclass(frozen=True)
class RunPlan:
    """Everything needed to start one run: the nodes and their parameter file.

    Attributes
    ----------
    scenario : ScenarioFile
        The scenario with the run's overrides applied (what the nodes see).
    mode : str
    overrides : dict
        Plant overrides of the run (``mode`` included).
    namespace : str
    bag : str
        The recorder's bag directory ("" = its default name).
    parameters : dict
        The run's parameter file (:func:`run_parameter_file`).
    params_file : Path
        Where it was written.
    nodes : list of NodeLaunch
        In start-up order (:func:`system_nodes`).
    """

    scenario: ScenarioFile
    mode: str
    overrides: dict[str, Any]
    namespace: str
    bag: str
    parameters: dict[str, Any]
    params_file: Path
    nodes: list[NodeLaunch]

    def node_table(self) -> list[dict[str, Any]]:
        """The nodes as plain data (launcher and launch file compare equal on it)."""
        return [n.as_dict() for n in self.nodes]


def _share_joint_names(doc: dict[str, Any], names: Any) -> None:
    """The plant's ``joint_names`` (a class-(1) file's, in its plant section) name the
    joints of the observer's and controller's inputs too, unless their own section
    names them (``ros2 run`` without the launcher: give them ``joint_names`` as well)."""
    if names is None:
        return
    for key, section in doc.items():
        if key.startswith("/**/") and key not in ("/**/plant", "/**/recorder"):
            section["ros__parameters"].setdefault("joint_names", [str(n) for n in names])


def _may_raise_priority() -> bool:
    """Root, CAP_SYS_NICE (bit 23 of the effective capabilities) or an RLIMIT_NICE."""
    import os
    import resource

    if os.geteuid() == 0 or resource.getrlimit(resource.RLIMIT_NICE)[0] > 20:
        return True
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            caps = next((ln.split()[1] for ln in f if ln.startswith("CapEff:")), "0")
        return bool(int(caps, 16) >> 23 & 1)
    except (OSError, ValueError):
        return False


def check_nice(option: str, nice: int) -> None:
    """Refuse a niceness outside -20..19, or below 0 that this user may not set.

    Raises
    ------
    ConfigError
        One line naming ``option`` (a process start would fail otherwise).
    """
    from ..config import ConfigError

    if not -20 <= int(nice) <= 19:
        raise ConfigError(f"{option}: {nice} is not in -20..19")
    if nice < 0 and not _may_raise_priority():
        raise ConfigError(
            f"{option} {nice}: a niceness below 0 needs CAP_SYS_NICE or a nice limit "
            "(/etc/security/limits.conf)"
        )


def prepare_run(
    scenario: str | Path,
    work_dir: str | Path,
    *,
    mode: str | None = None,
    duration: float | None = None,
    disturbance: str | None = None,
    seed: int | None = None,
    namespace: str = "",
    bag: str | Path = "",
    run_info: Mapping[str, Any] | None = None,
    recorder_parameters: Mapping[str, Any] | None = None,
    executor: str | None = None,
    recorder: bool = True,
    realtime_priority: int | None = None,
    compose: bool = False,
    fuse: bool = False,
    loop_cpus: tuple[int, ...] = (),
    recorder_cpus: tuple[int, ...] = (),
    recorder_nice: int = 0,
    loop_nice: int = 0,
) -> RunPlan:
    """Validate a run; write its parameter file and discovery profile into ``work_dir``.

    Used by the launcher and the launch file alike.

    The recorder gets the full, validated parameter set of the run
    (``parameters_yaml`` = :func:`ums_control.config.scenario_parameters` of the
    overridden scenario) and ``run_info`` (mode, namespace, overrides, expected
    sample count, plus ``run_info``).

    Parameters
    ----------
    scenario : str or Path
        Scenario name or file.
    work_dir : path
        Existing directory for ``<scenario>.run.yaml``.
    mode : {"lockstep", "realtime"}, optional
        Default: the scenario's ``plant.mode``.
    duration, disturbance, seed : optional
        Plant overrides.
    executor : {"single", "events"}, optional
        Executor of the loop nodes (``executor`` parameter; default: theirs). The
        recorder gets :data:`RECORDER_EXECUTOR` unless ``recorder_parameters`` set one.
    realtime_priority : int, optional
        ``realtime_priority`` (SCHED_FIFO 1-99, 0 off) of the plant, observer and
        controller; the recorder keeps the default scheduler.
    compose : bool
        Plant, observer and controller in one process (:func:`system_nodes`); the
        parameter file is the same.
    fuse : bool
        Observer and controller in one process, the estimate handed over by a call
        (:func:`system_nodes`); the plant's ``wait_for`` and the nodes'
        ``wait_subscribers`` count the estimate's subscribers without the controller.
    loop_cpus, recorder_cpus : tuple of int
        CPU affinity of the loop processes and of the recorder (empty: every CPU).
    loop_nice, recorder_nice : int
        Niceness of the loop processes and of the recorder (-20..19; below 0 refused
        without CAP_SYS_NICE or a nice limit, :func:`check_nice`).

    Raises
    ------
    ConfigError
        Invalid scenario or overrides (one line naming the file and the key).
    """
    from ..config import ConfigError, build_scenario, load_scenario, scenario_parameters

    sf = load_scenario(scenario)
    mode = mode or str(sf.sections["plant"]["mode"])
    try:
        overrides = run_overrides(mode=mode, duration=duration, disturbance=disturbance, seed=seed)
    except ValueError as exc:
        raise ConfigError(f"{sf.path}: {exc}") from None
    run_sf = build_scenario(apply_overrides(sf.raw, {"plant": overrides}), str(sf.path), sf.path)
    ns = normalize_namespace(namespace)
    info: dict[str, Any] = {
        "mode": mode,
        "namespace": ns or "/",
        "scenario_file": str(sf.path),
        "overrides": dict(overrides),
        "samples_expected": run_sf.scenario.run.steps + 1,
    }
    info.update(dict(run_info or {}))
    rec: dict[str, Any] = {
        "parameters_yaml": yaml.safe_dump(scenario_parameters(run_sf), sort_keys=False),
        "run_info": yaml.safe_dump(info, sort_keys=False),
    }
    if bag:
        rec["bag"] = str(bag)
    rec.update(dict(recorder_parameters or {}))
    doc = run_parameter_file(
        sf.raw,
        mode=mode,
        plant_overrides={k: v for k, v in overrides.items() if k != "mode"},
        recorder_parameters=rec,
        exit_on_done=True,
        recorder=recorder,
        fuse=fuse,
    )
    _share_joint_names(doc, run_sf.sections["plant"].get("joint_names"))
    if executor is not None:
        if executor not in ("single", "events"):
            raise ConfigError(f"executor: {executor!r} is not one of single, events")
        doc["/**"]["ros__parameters"]["executor"] = executor
    if realtime_priority is not None:
        prio = int(realtime_priority)
        if not 0 <= prio <= 99:
            raise ConfigError(f"realtime_priority: {prio} is not in 0..99")
        for key, section in doc.items():
            if key.startswith("/**/") and key != "/**/recorder":
                section["ros__parameters"]["realtime_priority"] = prio
    if recorder and "/**/recorder" in doc:
        rec_params = doc["/**/recorder"]["ros__parameters"]
        rec_params.setdefault("executor", RECORDER_EXECUTOR)
    path = Path(work_dir) / f"{sf.name}.run.yaml"
    path.write_text(parameter_file_text(doc), encoding="utf-8")
    profile = Path(work_dir) / DISCOVERY_PROFILE_NAME
    profile.write_text(DISCOVERY_PROFILE_XML, encoding="utf-8")
    check_nice("--nice", loop_nice)
    check_nice("--recorder-nice", recorder_nice)
    nodes = system_nodes(
        sf.model,
        path,
        namespace=ns,
        recorder=recorder,
        discovery_profile=profile,
        compose=compose,
        fuse=fuse,
        loop_cpus=tuple(loop_cpus),
        recorder_cpus=tuple(recorder_cpus),
        recorder_nice=int(recorder_nice),
        loop_nice=int(loop_nice),
    )
    return RunPlan(run_sf, mode, dict(overrides), ns, str(bag), doc, path, nodes)


__all__ = [
    "COMPOSE_MODULE",
    "FUSE_ARGUMENT",
    "FUSE_MODULE",
    "DISCOVERY_ANNOUNCEMENTS",
    "DISCOVERY_ENV_VAR",
    "DISCOVERY_PROFILE_NAME",
    "DISCOVERY_PROFILE_XML",
    "LOOP_QOS_DEPTH",
    "MODES",
    "NodeLaunch",
    "NodeRole",
    "PACKAGE",
    "PARTICIPANT_LEASE",
    "READY_TOPIC",
    "RECORDER_ENV",
    "RECORDER_EXECUTOR",
    "RunPlan",
    "check_nice",
    "READY_TYPE",
    "SETTLE_WITH_RECORDER",
    "WRITER_HEARTBEAT",
    "apply_overrides",
    "expected_publishers",
    "fusable",
    "node_names",
    "node_roles",
    "normalize_namespace",
    "parameter_file_text",
    "node_wait_subscribers",
    "plant_wait_for",
    "prepare_run",
    "run_overrides",
    "run_parameter_file",
    "system_nodes",
]
