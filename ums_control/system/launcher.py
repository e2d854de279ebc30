"""``ums-control run``: a whole system as separate ROS 2 processes, recorded into a bag.

:func:`run_system` starts the nodes of :func:`ums_control.system.nodes.system_nodes` —
recorder, controller, observer (FJM), plant — each as its own process
(``python -m ums_control.ros.<node> --ros-args --params-file SCENARIO.yaml -p ...``),
runs them for the scenario's duration and stops them in order, so the bag is
complete and closed.

Isolation
    Every process gets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (no DDS traffic
    leaves the machine) and a private ``ROS_DOMAIN_ID``: ``domain_id`` if given,
    else ``$ROS_DOMAIN_ID`` if set, else a random id in 100..232 (outside the
    commonly used low ids, within Fast DDS' valid range) that no participant on
    this host uses yet (:func:`domain_in_use`). ``AMENT_PREFIX_PATH``
    includes ``sys.prefix`` and ``PYTHONPATH`` this package, so the children find
    the message packages and ``ums_control`` without sourcing anything.

Start-up
    Every node starts at once (each spends most of its start-up importing rclpy and
    joining discovery; one after the other cost a second or more). The plant's
    ``wait_for`` holds sample 0 until the loop is connected, the plant's topics have
    every subscriber of the node table (the recorder included) matched, and the
    recorder has advertised ``recorder/ready`` (it has matched every publisher):
    nothing of the run is missed. Every node gets the run's Fast DDS discovery profile
    (:data:`ums_control.system.nodes.DISCOVERY_PROFILE_XML`), so nodes created up to
    4 s apart match at once instead of at the next 3 s announcement. A recorder that
    has not written its status file within :data:`STARTUP_TIMEOUT` fails the run.

Progress
    Read from the recorder's JSON status file (messages per topic, last ``/clock``):
    simulated time against the duration, a tqdm bar on stderr when it is a terminal.

Shutdown order (done, a node died, Ctrl-C / SIGTERM, or the wall-time limit)
    1. plant: exits by itself when done (``exit_on_done``), else SIGINT;
    2. recorder drained: its counts (``/diagnostics`` aside) unchanged for 0.5 s;
    3. SIGINT observer and controller, wait (5 s), SIGKILL stragglers;
    4. SIGINT recorder: it drains once more and closes the bag (MCAP summary,
       ``metadata.yaml``); wait (30 s), SIGKILL if it hangs, and then salvage
       the bag with :func:`ums_control.bag.salvage.recover_mcap`.

    Children run in their own process groups (a terminal's Ctrl-C reaches only
    the launcher, which then stops them in this order) and get SIGTERM should the
    launcher die (``PR_SET_PDEATHSIG``). :class:`StopSequence` is the same order for
    event-driven launchers (``launch/ums_control.launch.py``), :class:`DrainWatch`
    the drain condition of step 2.

Modules
    This module prepares a run (:func:`run_system`: the scenario, the bag, the work
    directory, the node table); :mod:`.run_states` runs it as a state machine
    (starting → waiting for the recorder → running → stopping → finalising);
    :mod:`.processes` starts and signals the node processes, :mod:`.stopping` is the
    stop order, :mod:`.run_report` the :class:`RunResult` and what it is made from.

Exit status: 0 done, 1 a node died or the run failed (the message names the
node; a node that logged an ERROR line before it exited, e.g. the plant's
"simulation diverged at t = ...", is quoted instead of its last output), 2
configuration error, 130 interrupted (the bag is closed all the same).

End of a realtime run: one more line, from the plant's last ``/diagnostics`` status
in the bag (:func:`plant_timing`, :func:`timing_line`): the rate achieved against
the nominal one, the samples that missed their deadline, the worst latency.
"""

from __future__ import annotations

import datetime as _dt
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from ..config import ConfigError, load_scenario
from . import nodes as node_table
from .processes import (
    DOMAIN_RANGE,
    NodeProcess,
    check_cpus,
    child_env,
    choose_domain_id,
    domain_in_use,
    free_domain_id,
    last_error,
    start_process,
)
from .run_report import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_USAGE,
    RunResult,
    plant_timing,
    read_status,
    timing_line,
)
from .run_states import STARTUP_TIMEOUT, RunSetup, RunState, SystemRun, Transition
from .stopping import (
    DRAIN_QUIET,
    DRAIN_TIMEOUT,
    NODE_STOP_TIMEOUT,
    POLL,
    RECORDER_STOP_TIMEOUT,
    DrainWatch,
    StopSequence,
    StopStep,
)


class RunError(RuntimeError):
    """The run could not be set up (bag exists, scenario invalid, ...)."""


def default_bag(scenario: str) -> Path:
    """``bags/<scenario>_<date-time>`` (relative to the working directory)."""
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path("bags") / f"{scenario}_{stamp}"


def run_system(
    scenario: str | Path,
    *,
    mode: str | None = None,
    duration: float | None = None,
    bag: str | Path | None = None,
    json_path: str | Path | None = None,
    disturbance: str | None = None,
    seed: int | None = None,
    namespace: str = "",
    domain_id: int | None = None,
    progress: bool | None = None,
    verbose: bool = True,
    wall_timeout: float | None = None,
    keep_logs: bool = False,
    on_poll: Callable[[dict[str, Any]], None] | None = None,
    env: Mapping[str, str] | None = None,
    executor: str | None = "events",
    work_parent: str | Path | None = None,
    realtime_priority: int | None = None,
    compose: bool = False,
    fuse: bool = False,
    cpus: tuple[int, ...] = (),
    recorder_cpus: tuple[int, ...] = (),
    recorder_nice: int = 0,
    loop_nice: int = 0,
) -> RunResult:
    """Run a scenario through the ROS nodes as separate processes, recording a bag.

    Parameters
    ----------
    scenario : str or Path
        Scenario name or YAML file.
    mode : {"lockstep", "realtime"}, optional
        Default: the scenario's ``plant.mode``.
    duration : float, optional
        Simulated time T [s] (default: the scenario's).
    bag : path, optional
        Bag directory to create (default ``bags/<scenario>_<date-time>``).
    json_path : path, optional
        Write ``run_json.metrics_json`` of the recorded run here (as ``simulate --json``).
    disturbance, seed : optional
        Plant overrides.
    namespace : str
        Namespace of every node.
    domain_id : int, optional
        ROS_DOMAIN_ID (see :func:`choose_domain_id`).
    progress : bool, optional
        tqdm bar on stderr; default: when stderr is a terminal.
    verbose : bool
        One-line messages on stderr (start, failure, summary).
    wall_timeout : float, optional
        Stop (as a failure) after this many wall-clock seconds; default
        ``max(120, 20·T)`` in lock-step, ``T + 60`` in realtime.
    keep_logs : bool
        Keep the work directory (node logs, run parameter file, status file) also
        after a clean or interrupted run (it is always kept after a failure).
    on_poll : callable, optional
        Called about every 50 ms with ``{"pids", "sim_time", "counts", "state"}``
        (tests use it to disturb a running system).
    env : mapping, optional
        Base environment of the children (default ``os.environ``).
    executor : {"events", "single"} or None
        Executor of the plant, observer and controller. Default ``events`` (rclpy's
        EventsExecutor: about four times the lock-step throughput of the
        SingleThreadedExecutor here); ``None`` leaves it to the nodes
        (``$UMS_EXECUTOR``, else ``events``). The recorder runs
        :data:`ums_control.system.nodes.RECORDER_EXECUTOR` (it drains its
        subscriptions on a timer, see :mod:`ums_control.ros.recorder_node`).
    work_parent : path, optional
        Where the work directory is created (default: the system's temp dir).
    realtime_priority : int, optional
        SCHED_FIFO priority of the plant, observer and controller processes
        (``realtime_priority`` parameter; 0 or None: the default scheduler).
    compose : bool
        Plant, observer and controller in one process (``ums-control run --compose``,
        :data:`ums_control.system.nodes.COMPOSE_MODULE`), the recorder in its own: the
        same parameter file and bag; node logs and exit codes under ``plant``.
    fuse : bool
        Observer and controller in one process, the estimate handed to the controller
        by a function call and still published (``ums-control run --fuse``,
        :data:`ums_control.system.nodes.FUSE_MODULE`; with ``compose``, in the composed
        process): the same bag; node logs and exit codes under ``controller``.
    cpus, recorder_cpus : tuple of int
        CPU affinity of the plant, observer and controller processes (``--cpus``) and
        of the recorder (``--recorder-cpus``); empty: every CPU.
    loop_nice, recorder_nice : int
        Niceness (-20..19) of the plant, observer and controller processes (``--nice``)
        and of the recorder (``--recorder-nice``): on the default scheduler, the loop's
        share of a loaded CPU (below 0 needs CAP_SYS_NICE or a nice limit).

    Returns
    -------
    RunResult

    Raises
    ------
    ConfigError
        Invalid scenario or overrides, bag directory already exists, the MuJoCo
        engine selected without ``mujoco`` installed.
    """
    t_start = time.monotonic()

    def say(text: str) -> None:
        if verbose:
            print(text, file=sys.stderr, flush=True)

    dom = choose_domain_id(domain_id, env)
    sf = load_scenario(scenario)
    name = sf.name
    if getattr(sf.scenario, "engine", "builtin") == "mujoco":  # fail before starting nodes
        from ..core.mujoco_fjm import import_mujoco

        try:
            import_mujoco()
        except ValueError as exc:
            raise ConfigError(f"{sf.path}: plant.engine: {exc}") from None
    bag_path = Path(bag) if bag is not None else default_bag(name)
    bag_path = bag_path.resolve()
    if bag_path.exists():
        raise ConfigError(f"{bag_path}: already exists (choose another --bag)")
    if work_parent is not None:
        Path(work_parent).mkdir(parents=True, exist_ok=True)
    work = Path(
        tempfile.mkdtemp(
            prefix=f"ums_run_{name}_", dir=None if work_parent is None else str(work_parent)
        )
    )
    status_path = work / "recorder_status.json"
    try:
        plan = node_table.prepare_run(
            scenario,
            work,
            mode=mode,
            duration=duration,
            disturbance=disturbance,
            seed=seed,
            namespace=namespace,
            bag=bag_path,
            run_info={
                "domain_id": dom,
                "launcher": "ums_control.system.launcher.run_system",
                "started": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            },
            recorder_parameters={"status_file": str(status_path)},
            executor=executor,
            realtime_priority=realtime_priority,
            compose=compose,
            fuse=fuse,
            loop_cpus=check_cpus(cpus),
            recorder_cpus=check_cpus(recorder_cpus),
            recorder_nice=recorder_nice,
            loop_nice=loop_nice,
        )
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    sf = plan.scenario
    for w in sf.warnings:
        say(f"warning: {w}")
    duration_s = float(sf.sections["plant"]["duration"])
    bag_path.parent.mkdir(parents=True, exist_ok=True)
    child = child_env(dom, env)
    child.setdefault("ROS_LOG_DIR", str(work / "ros_log"))
    if wall_timeout is None:
        lockstep = plan.mode == "lockstep"
        wall_timeout = max(120.0, 20.0 * duration_s) if lockstep else duration_s + 60.0
    setup = RunSetup(
        name=sf.name,
        model=sf.model,
        mode=plan.mode,
        duration=duration_s,
        steps=sf.scenario.run.steps,
        dt=sf.scenario.run.dt,
        namespace=plan.namespace,
        nodes=plan.nodes,
        work=work,
        status_path=status_path,
        child=child,
        t_start=t_start,
        wall_timeout=wall_timeout,
        show_bar=sys.stderr.isatty() if progress is None else bool(progress),
        json_path=json_path,
        keep_logs=keep_logs,
    )
    result = RunResult(
        exit_code=EXIT_FAILED,
        bag=bag_path,
        scenario=sf.name,
        model=sf.model,
        mode=plan.mode,
        duration=duration_s,
        domain_id=dom,
        namespace=plan.namespace or "/",
        log_dir=work,
    )
    return SystemRun(setup, result, say, start=start_process, on_poll=on_poll).run()


__all__ = [
    "DOMAIN_RANGE",
    "DRAIN_QUIET",
    "DRAIN_TIMEOUT",
    "DrainWatch",
    "EXIT_FAILED",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_USAGE",
    "NODE_STOP_TIMEOUT",
    "NodeProcess",
    "POLL",
    "RECORDER_STOP_TIMEOUT",
    "RunError",
    "RunResult",
    "RunSetup",
    "RunState",
    "STARTUP_TIMEOUT",
    "StopSequence",
    "StopStep",
    "SystemRun",
    "Transition",
    "child_env",
    "choose_domain_id",
    "default_bag",
    "domain_in_use",
    "free_domain_id",
    "last_error",
    "plant_timing",
    "read_status",
    "run_system",
    "timing_line",
]
