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
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from .. import interface as itf
from ..core.simulate import NOT_ON_NODES
from ..systems import ConfigError, system_for

if TYPE_CHECKING:
    from ..config import ScenarioFile

PACKAGE = "ums_control"
MODES = ("lockstep", "realtime")
READY_TOPIC = "recorder/ready"
"""Relative topic the recorder advertises (std_msgs/Empty) once it is matched with every
publisher of the system; the plant waits for it before sample 0 (``wait_for``)."""
READY_TYPE = "std_msgs/msg/Empty"
LOOP_QOS_DEPTH = 5000
"""``qos_depth`` of the plant, observer and controller in a run (the node default is 1000).

The writers' reliable keep-last history is what a late reader can still get back:
the lock-step loop waits for its own nodes, not for the recorder, so a recorder that
falls behind by more than this many samples loses them for good. Measured (lock-step
at ~900 samples/s, recorder stopped with SIGSTOP for 2 s): depth 1000 lost ~940
samples per topic, 5000 nothing. The history only grows while a reader lags, so the
loop's RSS and numbers do not change (one message in flight)."""
RECORDER_ENV: tuple[tuple[str, str], ...] = (("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4"),)
"""Environment of the recorder process: Fast DDS over UDP loopback only, so the loop's
writers reach it by UDP while the loop nodes keep shared memory among themselves.
Why: with the loop history at 1000 and the recorder stopped (SIGSTOP) in a lock-step
run, one hand-run trial each on shared memory lost 8 ground-truth samples in a 0.8 s
stall, and in a 2 s stall ~940 samples per plant topic plus every controller message
after it (the writers gave the reader's shared-memory port up); over UDP the 2 s
stall lost only what the history could not hold. With :data:`LOOP_QOS_DEPTH` 5000
neither transport has lost a message in the ``stall`` part of ``ums-control
benchmark --load`` (README load table). The CPU per message is the same for both
transports. A ``FASTDDS_BUILTIN_TRANSPORTS`` already in the environment wins."""
SETTLE_WITH_RECORDER = 0.0
"""The plant's ``wait_settle`` [s] in a recorded run (the node default is 0.25 s).

The settle is a margin for matches the plant cannot see. In a recorded run there are
none left: the plant counts its own writers' and reader's matches, the recorder says
``ready`` only once its readers matched every publisher, and the observer and
controller hold their first output until their own writers matched every reader
(``wait_subscribers``). A scenario's ``wait_settle`` wins."""
DISCOVERY_ENV_VAR = "FASTRTPS_DEFAULT_PROFILES_FILE"
"""The variable Fast DDS 2.x (Jazzy's) reads its default XML profiles from."""
DISCOVERY_PROFILE_NAME = "fastdds_discovery.xml"
"""File name of :data:`DISCOVERY_PROFILE_XML` in a run's work directory."""
DISCOVERY_ANNOUNCEMENTS = (40, 0.1)
"""Initial participant announcements of every node of a run: (count, period [s]).

Fast DDS' default is 5 every 0.1 s, then one every 3 s. The recorder runs on UDP only
(:data:`RECORDER_ENV`) and the loop nodes on shared memory and UDP; between two such
participants a node created after the other's first 0.5 s matched only at the other's
next 3 s announcement (hand-run pairs of processes, one UDP-only, created 0.5-2 s
apart: matched 1.3-3.0 s after the later one was created; with the same transports on
both, or created at once, within 0.03 s). With 40 announcements (4 s) every pair
created within 4 s of each other matched within 0.03 s in the same trials. Only the
start-up is affected: afterwards the participants announce every 3 s as before."""
PARTICIPANT_LEASE = 120.0
"""Participant lease duration [s] of every node of a run (Fast DDS' default is 20 s).

A participant that sends nothing for its lease is dropped by its peers: a reliable
writer forgets the dropped reader with everything it had not acknowledged, matches it
again when it is heard from, and, the topics being volatile, sends it only what comes
after. That was the recorder stall that lost exactly the stall on one topic or all
(``test_a_stalled_recorder_loses_nothing``, a stall of 1,800 lock-step samples): on a
loaded machine those samples took more than 20 s of wall time. Measured (real time at
100 Hz, recorder stopped with SIGSTOP, one hand-run trial each, load ~8): a 10 s stall
lost nothing, a 25 s stall lost exactly the stall on every topic (2,473 samples, no
unmatched event at the recorder's readers: the writers had dropped it), the same 25 s
stall with a 60 s lease nothing. The cost: a killed node stays in its peers' graph for
this long (a dead reader of a reliable writer is harmless there: the history is
keep-last and the writer does not block)."""
WRITER_HEARTBEAT = 0.1
"""Heartbeat period [s] of every reliable writer of a run (Fast DDS' default is 3 s).

A reader that fell behind (the recorder stopped, or starved on a loaded machine) asks for
what it missed only when a heartbeat comes, and a writer repeats at most what its socket
buffers take per round: at 3 s a round, a recorder stalled across the end of a 4 s
lock-step run lost the ~2,000 samples of ``joint_states/estimate`` and
``controller/status`` it missed, because the observer and controller waited 3.5 s for
acknowledgements as they stopped (``test_a_recorder_stalled_at_the_end_loses_nothing``).
Ten heartbeats a second cost a few small packets per writer and second."""
DISCOVERY_PROFILE_XML = f"""<?xml version="1.0" encoding="UTF-8" ?>
<!-- ums_control: the default participant profile of the nodes of one run
     (ums_control.system.nodes.PARTICIPANT_LEASE, DISCOVERY_ANNOUNCEMENTS). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="ums_control_run" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>{round(PARTICIPANT_LEASE)}</sec></leaseDuration>
          <initialAnnouncements>
            <count>{DISCOVERY_ANNOUNCEMENTS[0]}</count>
            <period><nanosec>{round(DISCOVERY_ANNOUNCEMENTS[1] * 1e9)}</nanosec></period>
          </initialAnnouncements>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="ums_control_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>{int(WRITER_HEARTBEAT)}</sec>
        <nanosec>{round((WRITER_HEARTBEAT - int(WRITER_HEARTBEAT)) * 1e9)}</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
"""
"""Fast DDS XML of :data:`PARTICIPANT_LEASE`, :data:`DISCOVERY_ANNOUNCEMENTS` and
:data:`WRITER_HEARTBEAT`, given to
every node of a run through :data:`DISCOVERY_ENV_VAR` (a profiles file already set in the
environment wins)."""
COMPOSE_MODULE = "ums_control.ros.compose"
"""The module of a composed run's one loop process (``ums-control run --compose``): plant,
observer (FJM) and controller on one executor, each reading its own section."""
RECORDER_EXECUTOR = "events"
"""Executor of the recorder. Its subscriptions are not spun by the executor but
drained by a 5 ms timer (``take: drain``, :mod:`ums_control.ros.recorder_node`), so
the executor only runs timers. With the SingleThreadedExecutor the recorder still
used ~76 % of a core at 1 kHz real time, most of it (py-spy, one hand-run trial)
rebuilding the wait set; with the EventsExecutor ~13-23 % (the ``CPU recorder`` rows
of ``ums-control benchmark``). Before the drain, the EventsExecutor dispatching one
callback per message fell behind and lost samples."""


@dataclass(frozen=True)
class NodeRole:
    """A node of the system.

    Attributes
    ----------
    name : str
        Default node name, also its section of the scenario file.
    module : str
        Python module whose ``main()`` runs it (``python -m module``).
    executable : str
        ``ros2 run ums_control <executable>`` name (``resource/bin``).
    publishes, subscribes : tuple of str
        Topic names (relative, or absolute ``/clock`` / ``/diagnostics``).
    """

    name: str
    module: str
    executable: str
    publishes: tuple[str, ...]
    subscribes: tuple[str, ...]


def _roles(model: str) -> tuple[NodeRole, ...]:
    system = system_for(model)
    if not system.runs_on_nodes:
        raise ConfigError(f"model {model!r} {NOT_ON_NODES}")
    loop = tuple(
        NodeRole(role, f"ums_control.ros.{role}_node", f"{role}_node", pubs, subs)
        for role, pubs, subs in system.node_topics
    )
    recorder = NodeRole(
        "recorder",
        "ums_control.ros.recorder_node",
        "recorder_node",
        (READY_TOPIC,),
        tuple(system.topics),
    )
    return (*loop, recorder)


def node_roles(model: str) -> tuple[NodeRole, ...]:
    """The nodes of a ``model`` system: plant, observer (FJM only), controller, recorder."""
    return _roles(model)


def node_names(model: str) -> tuple[str, ...]:
    """Names of the nodes of a ``model`` system, in start-up order."""
    return tuple(r.name for r in _roles(model))


def expected_publishers(model: str) -> dict[str, int]:
    """Topic → number of system nodes publishing it (what the recorder waits to match)."""
    out: dict[str, int] = {t: 0 for t in system_for(model).topics}
    for role in _roles(model):
        if role.name == "recorder":
            continue
        for t in role.publishes:
            if t in out:
                out[t] += 1
    return out


def plant_wait_for(model: str, mode: str, recorder: bool = True) -> list[str]:
    """The plant's ``wait_for``: the loop (``auto``) and, with a recorder, the recorder.

    With a recorder, in both modes: every topic the plant publishes (but ``/clock``,
    which every sim-time node subscribes, ``/diagnostics`` and the transient-local
    ``plant/done``, which reaches late subscribers anyway) must have as many
    matched subscribers as the table has subscribing nodes, the controller's topics
    their publisher and subscriber, and the recorder must have advertised
    :data:`READY_TOPIC` (it does once it has matched every publisher of the system),
    so that sample 0 is recorded (``auto`` alone is empty in realtime).
    """
    out = ["auto"]
    if not recorder:
        return out
    if mode not in MODES:
        raise ValueError(f"mode {mode!r} is not one of {', '.join(MODES)}")
    roles = _roles(model)
    for role in roles:
        if role.name == "recorder":
            continue
        for topic in role.publishes:
            if topic in (itf.TOPIC_CLOCK, itf.TOPIC_DIAGNOSTICS, itf.TOPIC_RUN_DONE):
                continue
            subs = sum(1 for r in roles if topic in r.subscribes)
            out.append(f"{topic}:{subs}:1")
    out.append(f"{READY_TOPIC}:0:1")
    return out


def node_wait_subscribers(model: str, name: str) -> list[str]:
    """``wait_subscribers`` of the observer or controller ``name``: each loop topic it
    publishes (not ``/diagnostics``) with the number of nodes of the table, the recorder
    included, that subscribe it (``topic:n``)."""
    roles = _roles(model)
    role = next(r for r in roles if r.name == name)
    return [
        f"{topic}:{sum(1 for r in roles if topic in r.subscribes)}"
        for topic in role.publishes
        if topic != itf.TOPIC_DIAGNOSTICS
    ]


@dataclass(frozen=True)
class NodeLaunch:
    """One node to start.

    Attributes
    ----------
    name : str
        Node name (``-r __node:=``).
    module, executable : str
        See :class:`NodeRole`.
    namespace : str
        ``-r __ns:=`` ("" for the root namespace).
    params_files : tuple of str
        ``--params-file`` arguments, in order (the run's parameter file).
    remappings : tuple of (str, str)
        ``-r from:=to`` rules: under a namespace ``/clock`` → ``clock``, so each
        namespaced system runs on its own sim clock (``/<ns>/clock``; two plants on
        one ``/clock`` would make every node's sim time jump between the runs).
    env : tuple of (str, str)
        Extra environment of the process (defaults: variables already set win);
        :data:`RECORDER_ENV` for the recorder.
    hosts : tuple of str
        The nodes a composed process runs (:data:`COMPOSE_MODULE`, ``run --compose``),
        each under its own default name (no ``__node`` remapping); empty for a process
        of one node.
    """

    name: str
    module: str
    executable: str
    namespace: str
    params_files: tuple[str, ...]
    remappings: tuple[tuple[str, str], ...] = ()
    env: tuple[tuple[str, str], ...] = ()
    hosts: tuple[str, ...] = ()

    def environment(self, base: Mapping[str, str]) -> dict[str, str]:
        """``base`` with :attr:`env` added where ``base`` does not set the variable."""
        out = dict(base)
        for key, value in self.env:
            out.setdefault(key, value)
        return out

    def ros_args(self) -> list[str]:
        """``--ros-args`` of a process running this node."""
        out = ["--ros-args"] if self.hosts else ["--ros-args", "-r", f"__node:={self.name}"]
        if self.namespace:
            out += ["-r", f"__ns:={self.namespace}"]
        for src, dst in self.remappings:
            out += ["-r", f"{src}:={dst}"]
        for f in self.params_files:
            out += ["--params-file", f]
        return out

    def as_dict(self) -> dict[str, Any]:
        """Plain-data view (what the launch file and the tests compare)."""
        return {
            "name": self.name,
            "module": self.module,
            "executable": self.executable,
            "namespace": self.namespace,
            "params_files": list(self.params_files),
            "remappings": [list(r) for r in self.remappings],
            "env": [list(e) for e in self.env],
            **({"hosts": list(self.hosts)} if self.hosts else {}),
        }


def normalize_namespace(namespace: str | None) -> str:
    """``""`` for the root namespace, else ``/a/b`` (leading slash, no trailing one)."""
    ns = (namespace or "").strip().strip("/")
    return f"/{ns}" if ns else ""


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
    exit_on_done, recorder : bool
        See :func:`system_nodes`.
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
                params["wait_for"] = plant_wait_for(model, mode, recorder)
                if recorder:
                    params.setdefault("wait_settle", SETTLE_WITH_RECORDER)
            elif recorder:
                params["wait_subscribers"] = node_wait_subscribers(model, role.name)
        doc[f"/**/{role.name}"] = {"ros__parameters": params}
    return doc


def parameter_file_text(doc: Mapping[str, Any]) -> str:
    """YAML text of a :func:`run_parameter_file` document."""
    return yaml.safe_dump(dict(doc), sort_keys=False, allow_unicode=True)


def system_nodes(
    model: str,
    params_file: str | Path,
    *,
    namespace: str = "",
    recorder: bool = True,
    discovery_profile: str | Path | None = None,
    compose: bool = False,
) -> list[NodeLaunch]:
    """The nodes of one run, in start-up order: recorder, controller, observer, plant.

    They may start at once: the plant holds sample 0 until every subscriber is matched
    (``wait_for``). Every node reads the same ``params_file``
    (:func:`run_parameter_file`); under a namespace ``/clock`` is remapped into it
    (:attr:`NodeLaunch.remappings`); with ``discovery_profile`` (the file of
    :data:`DISCOVERY_PROFILE_XML`) every node gets it as :data:`DISCOVERY_ENV_VAR`.
    With ``compose`` the loop nodes are one process, :data:`COMPOSE_MODULE`, named
    ``plant`` (its exit is the run's end, as the plant's) and hosting them all
    (:attr:`NodeLaunch.hosts`); the recorder stays a process of its own.
    """
    ns = normalize_namespace(namespace)
    files = (str(params_file),)
    remaps = ((itf.TOPIC_CLOCK, itf.TOPIC_CLOCK.lstrip("/")),) if ns else ()
    common: tuple[tuple[str, str], ...] = (
        ((DISCOVERY_ENV_VAR, str(discovery_profile)),) if discovery_profile else ()
    )
    out = [
        NodeLaunch(
            r.name,
            r.module,
            r.executable,
            ns,
            files,
            remaps,
            (*(RECORDER_ENV if r.name == "recorder" else ()), *common),
        )
        for r in _roles(model)
        if recorder or r.name != "recorder"
    ]
    rec = [n for n in out if n.name == "recorder"]
    loop = [n for n in out if n.name != "recorder"]
    if compose:
        hosts = tuple(n.name for n in loop)
        loop = [NodeLaunch("plant", COMPOSE_MODULE, "", ns, files, remaps, common, hosts)]
    return rec + loop[::-1]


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
    nodes = system_nodes(
        sf.model, path, namespace=ns, recorder=recorder, discovery_profile=profile, compose=compose
    )
    return RunPlan(run_sf, mode, dict(overrides), ns, str(bag), doc, path, nodes)


__all__ = [
    "COMPOSE_MODULE",
    "DISCOVERY_ANNOUNCEMENTS",
    "DISCOVERY_ENV_VAR",
    "DISCOVERY_PROFILE_NAME",
    "DISCOVERY_PROFILE_XML",
    "MODES",
    "NodeLaunch",
    "NodeRole",
    "PACKAGE",
    "PARTICIPANT_LEASE",
    "READY_TOPIC",
    "RunPlan",
    "READY_TYPE",
    "SETTLE_WITH_RECORDER",
    "apply_overrides",
    "expected_publishers",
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
