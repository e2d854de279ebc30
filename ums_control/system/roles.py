"""The node table of a ums_control system: which nodes, which executables, which topics.

:func:`node_roles` — the nodes of a model (plant, observer for the FJM, controller,
recorder) with the topics each publishes and subscribes; from them what the
recorder waits for (:func:`expected_publishers`), the plant's ``wait_for``
(:func:`plant_wait_for`) and the observer's and controller's ``wait_subscribers``
(:func:`node_wait_subscribers`); :func:`system_nodes` — the processes of one run
(:class:`NodeLaunch`: name, module, namespace, ``--ros-args``, environment). No
rclpy import here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .. import interface as itf
from ..core.simulate import NOT_ON_NODES
from ..systems import ConfigError, system_for

if TYPE_CHECKING:
    pass

from .dds import DISCOVERY_ENV_VAR, RECORDER_ENV

PACKAGE = "ums_control"
MODES = ("lockstep", "realtime")
READY_TOPIC = "recorder/ready"
"""Relative topic the recorder advertises (std_msgs/Empty) once it is matched with every
publisher of the system; the plant waits for it before sample 0 (``wait_for``)."""
READY_TYPE = "std_msgs/msg/Empty"
COMPOSE_MODULE = "ums_control.ros.compose"
"""The module of a composed run's one loop process (``ums-control run --compose``): plant,
observer (FJM) and controller on one executor, each reading its own section."""
FUSE_MODULE = "ums_control.ros.fuse"
"""The module of a fused run's observer and controller (``ums-control run --fuse``): one
process, the estimate handed to the controller by a function call (still published)."""
FUSE_ARGUMENT = "--fuse"
""":data:`COMPOSE_MODULE`'s argument for a composed run fused as well."""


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


def fusable(model: str) -> bool:
    """Whether a ``model`` system has an observer to fuse with its controller (``--fuse``)."""
    return any(role == "observer" for role, _p, _s in system_for(model).node_topics)


def _roles(model: str, fuse: bool = False) -> tuple[NodeRole, ...]:
    """The node table; ``fuse``: the controller takes the estimate by call, not the topic."""
    system = system_for(model)
    if not system.runs_on_nodes:
        raise ConfigError(f"model {model!r} {NOT_ON_NODES}")
    if fuse and not fusable(model):
        raise ConfigError(f"model {model!r} has no observer: nothing to fuse (--fuse)")
    loop = tuple(
        NodeRole(
            role,
            f"ums_control.ros.{role}_node",
            f"{role}_node",
            pubs,
            tuple(t for t in subs if not (fuse and t == itf.TOPIC_ESTIMATE)),
        )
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


def plant_wait_for(model: str, mode: str, recorder: bool = True, fuse: bool = False) -> list[str]:
    """The plant's ``wait_for``: the loop (``auto``) and, with a recorder, the recorder.

    With a recorder, in both modes: every topic the plant publishes (but ``/clock``,
    which every sim-time node subscribes, ``/diagnostics`` and the transient-local
    ``plant/done``, which reaches late subscribers anyway) must have as many
    matched subscribers as the table has subscribing nodes, the controller's topics
    their publisher and subscriber, and the recorder must have advertised
    :data:`READY_TOPIC` (it does once it has matched every publisher of the system),
    so that sample 0 is recorded (``auto`` alone is empty in realtime).

    ``fuse`` (observer and controller in one process, the estimate by call): the
    estimate's subscribers are the recorder alone; without a recorder ``auto``, whose
    estimate condition wants a subscriber, is spelled out without it.
    """
    out = ["auto"]
    if fuse and not recorder:
        if mode != "lockstep":
            return []
        waits = system_for(model).lockstep_waits
        return [f"{t}:{0 if t == itf.TOPIC_ESTIMATE else s}:{p}" for t, s, p in waits]
    if not recorder:
        return out
    if mode not in MODES:
        raise ValueError(f"mode {mode!r} is not one of {', '.join(MODES)}")
    roles = _roles(model, fuse)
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


def node_wait_subscribers(model: str, name: str, fuse: bool = False) -> list[str]:
    """``wait_subscribers`` of the observer or controller ``name``: each loop topic it
    publishes (not ``/diagnostics``) with the number of nodes of the table, the recorder
    included, that subscribe it (``topic:n``; ``fuse``: the table of a fused run)."""
    roles = _roles(model, fuse)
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
        The nodes a composed process runs (:data:`COMPOSE_MODULE`, ``run --compose``;
        :data:`FUSE_MODULE`, ``run --fuse``), each under its own default name (no
        ``__node`` remapping); empty for a process of one node.
    arguments : tuple of str
        Arguments of the module before ``--ros-args`` (:data:`FUSE_ARGUMENT`).
    cpus : tuple of int
        CPU affinity of the process (``run --cpus``; empty: every CPU).
    nice : int
        Niceness of the process (``run --nice``, ``--recorder-nice``; 0: unchanged).
    """

    name: str
    module: str
    executable: str
    namespace: str
    params_files: tuple[str, ...]
    remappings: tuple[tuple[str, str], ...] = ()
    env: tuple[tuple[str, str], ...] = ()
    hosts: tuple[str, ...] = ()
    arguments: tuple[str, ...] = ()
    cpus: tuple[int, ...] = ()
    nice: int = 0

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
            **({"arguments": list(self.arguments)} if self.arguments else {}),
            **({"cpus": list(self.cpus)} if self.cpus else {}),
            **({"nice": self.nice} if self.nice else {}),
        }


def normalize_namespace(namespace: str | None) -> str:
    """``""`` for the root namespace, else ``/a/b`` (leading slash, no trailing one)."""
    ns = (namespace or "").strip().strip("/")
    return f"/{ns}" if ns else ""


def system_nodes(
    model: str,
    params_file: str | Path,
    *,
    namespace: str = "",
    recorder: bool = True,
    discovery_profile: str | Path | None = None,
    compose: bool = False,
    fuse: bool = False,
    loop_cpus: tuple[int, ...] = (),
    recorder_cpus: tuple[int, ...] = (),
    recorder_nice: int = 0,
    loop_nice: int = 0,
) -> list[NodeLaunch]:
    """The nodes of one run, in start-up order: recorder, controller, observer, plant.

    They may start at once: the plant holds sample 0 until every subscriber is matched
    (``wait_for``). Every node reads the same ``params_file``
    (:func:`run_parameter_file`); under a namespace ``/clock`` is remapped into it
    (:attr:`NodeLaunch.remappings`); with ``discovery_profile`` (the file of
    :data:`DISCOVERY_PROFILE_XML`) every node gets it as :data:`DISCOVERY_ENV_VAR`.
    With ``compose`` the loop nodes are one process, :data:`COMPOSE_MODULE`, named
    ``plant`` (its exit is the run's end, as the plant's) and hosting them all
    (:attr:`NodeLaunch.hosts`); the recorder stays a process of its own. With ``fuse``
    observer and controller are one process, :data:`FUSE_MODULE`, named ``controller``
    (with ``compose`` too: the composed process gets :data:`FUSE_ARGUMENT`).
    ``loop_cpus`` / ``recorder_cpus``: the CPU affinity of the loop processes / the
    recorder; ``loop_nice`` / ``recorder_nice``: their niceness (:attr:`NodeLaunch.cpus`,
    :attr:`NodeLaunch.nice`).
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
    rec = [
        replace(n, cpus=tuple(recorder_cpus), nice=int(recorder_nice))
        for n in out
        if n.name == "recorder"
    ]
    loop = [n for n in out if n.name != "recorder"]
    if fuse and not fusable(model):
        raise ConfigError(f"model {model!r} has no observer: nothing to fuse (--fuse)")
    cpus = tuple(loop_cpus)
    if compose:
        hosts = tuple(n.name for n in loop)
        extra = (FUSE_ARGUMENT,) if fuse else ()
        loop = [NodeLaunch("plant", COMPOSE_MODULE, "", ns, files, remaps, common, hosts, extra)]
    elif fuse:
        hosts = ("observer", "controller")
        fused = NodeLaunch("controller", FUSE_MODULE, "", ns, files, remaps, common, hosts)
        loop = [n for n in loop if n.name not in hosts] + [fused]
    loop = [replace(n, cpus=cpus, nice=int(loop_nice)) for n in loop]
    return rec + loop[::-1]
