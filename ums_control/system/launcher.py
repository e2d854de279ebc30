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

Exit status: 0 done, 1 a node died or the run failed (the message names the
node; a node that logged an ERROR line before it exited, e.g. the plant's
"simulation diverged at t = ...", is quoted instead of its last output), 2
configuration error, 130 interrupted (the bag is closed all the same).

End of a realtime run: one more line, from the plant's last ``/diagnostics`` status
in the bag (:func:`plant_timing`, :func:`timing_line`): the rate achieved against
the nominal one, the samples that missed their deadline, the worst latency.
"""

from __future__ import annotations

import contextlib
import ctypes
import datetime as _dt
import json
import os
import random
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from .. import interface as itf
from ..config import ConfigError, load_scenario
from ..systems import system_for
from . import nodes as node_table

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130

DOMAIN_RANGE = (100, 232)
"""Range of the random private ROS_DOMAIN_ID."""
STARTUP_TIMEOUT = 60.0
"""Seconds for the recorder to come up and the plant to reach sample 0."""
NODE_STOP_TIMEOUT = 5.0
RECORDER_STOP_TIMEOUT = 30.0
DRAIN_QUIET = 0.5
DRAIN_TIMEOUT = 10.0
POLL = 0.05

_PACKAGE_ROOT = Path(__file__).resolve().parents[2]


class RunError(RuntimeError):
    """The run could not be set up (bag exists, scenario invalid, ...)."""


@dataclass
class NodeProcess:
    """A started node process."""

    name: str
    cmd: list[str]
    proc: subprocess.Popen[bytes]
    log_path: Path
    log: IO[bytes]
    killed: bool = False

    @property
    def pid(self) -> int:
        """Process id."""
        return int(self.proc.pid)

    def alive(self) -> bool:
        """Still running."""
        return self.proc.poll() is None


@dataclass
class RunResult:
    """What :func:`run_system` did.

    Attributes
    ----------
    exit_code : int
        0 done, 1 failed (a node died, timeout), 2 configuration, 130 interrupted.
    bag : Path
        The bag directory (closed; or the salvaged copy when the recorder had to
        be killed).
    message : str
        One line: what happened (names the node that died).
    failed_node : str or None
    interrupted : bool
    counts : dict
        Messages recorded per topic (from the recorder's last status).
    sim_time : float
        Last sample time recorded [s].
    exit_codes : dict
        Exit code of every node process (negative: killed by that signal).
    metrics : dict or None
        ``report.metrics_json`` of the bag when asked (``json_path``).
    """

    exit_code: int
    bag: Path
    scenario: str
    model: str
    mode: str
    duration: float
    domain_id: int
    namespace: str
    message: str = ""
    failed_node: str | None = None
    interrupted: bool = False
    counts: dict[str, int] = field(default_factory=dict)
    sim_time: float = 0.0
    wall_time: float = 0.0
    exit_codes: dict[str, int | None] = field(default_factory=dict)
    log_dir: Path | None = None
    metrics: dict[str, Any] | None = None
    json_path: Path | None = None
    timing: dict[str, str] | None = None
    """Realtime: the plant's last ``/diagnostics`` key/values in the bag (:func:`plant_timing`)."""

    @property
    def ok(self) -> bool:
        """The run completed (exit code 0)."""
        return self.exit_code == EXIT_OK


# --------------------------------------------------------------------------- helpers


def domain_in_use(domain_id: int) -> bool:
    """Whether a DDS participant on this host already uses ``domain_id``.

    Fast DDS binds the metatraffic unicast port 7410 + 250·d (RTPS port mapping,
    participant 0) for the first participant of domain d on a host: when that
    UDP port cannot be bound, someone is there.
    """
    port = 7410 + 250 * int(domain_id)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        try:
            sock.bind(("0.0.0.0", port))
        except OSError:
            return True
    return False


def free_domain_id(rng: random.Random | None = None, tries: int = 50) -> int:
    """A random ROS_DOMAIN_ID in :data:`DOMAIN_RANGE` that no participant on this host uses."""
    r = rng or random.Random()
    d = r.randint(*DOMAIN_RANGE)
    for _ in range(tries):
        if not domain_in_use(d):
            return d
        d = r.randint(*DOMAIN_RANGE)
    return d


def choose_domain_id(domain_id: int | None = None, env: Mapping[str, str] | None = None) -> int:
    """``domain_id``, else ``$ROS_DOMAIN_ID``, else :func:`free_domain_id`."""
    if domain_id is not None:
        d = int(domain_id)
    else:
        text = (env if env is not None else os.environ).get("ROS_DOMAIN_ID", "").strip()
        if text:
            try:
                d = int(text)
            except ValueError:
                raise ConfigError(f"ROS_DOMAIN_ID: {text!r} is not an integer") from None
        else:
            d = free_domain_id()
    if not 0 <= d <= 232:
        raise ConfigError(f"domain id {d} is outside 0..232")
    return d


def child_env(domain_id: int, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment of every node process (see the module docstring)."""
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(int(domain_id))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_LOCALHOST_ONLY", None)  # deprecated in Jazzy; the range above rules
    prefixes = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if sys.prefix not in prefixes:
        prefixes.insert(0, sys.prefix)
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(prefixes)
    paths = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    if str(_PACKAGE_ROOT) not in paths:
        paths.insert(0, str(_PACKAGE_ROOT))
    env["PYTHONPATH"] = os.pathsep.join(paths)
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
    return env


def _preexec() -> None:  # pragma: no cover - runs in the child
    os.setpgid(0, 0)
    with contextlib.suppress(Exception):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG


def _describe_exit(code: int | None) -> str:
    if code is None:
        return "is still running"
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        return f"was killed by {name}"
    return f"exited with code {code}"


def _tail(path: Path, lines: int = 8) -> str:
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return ""
    return "\n".join(text.strip().splitlines()[-lines:])


_ERROR_LINE = re.compile(r"\[ERROR\] \[[^\]]*\] \[[^\]]*\]: (.*)")


def last_error(path: Path) -> str:
    """The message of the last ``[ERROR]`` line a node logged (rcutils' default format), or ""."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return ""
    found = ""
    for line in text.splitlines():
        m = _ERROR_LINE.search(line)
        if m:
            found = m.group(1).strip()
    return found


def plant_timing(bag: Path, namespace: str = "") -> dict[str, str] | None:
    """The key/values of the plant's last ``/diagnostics`` status in ``bag`` (None: none).

    ``/diagnostics`` is absolute: the status named ``<namespace>/plant`` is the one.
    """
    from ..bag import BagError, read_messages

    name = "/".join(p for p in (namespace.strip("/"), "plant") if p)
    last: dict[str, str] | None = None
    try:
        for m in read_messages(bag, topics=[itf.TOPIC_DIAGNOSTICS]):
            for st in m.decode().status:
                if str(st.name).lstrip("/") == name:
                    last = {str(kv.key): str(kv.value) for kv in st.values}
    except (BagError, ValueError):
        return None
    return last


def timing_line(values: Mapping[str, str]) -> str | None:
    """``real time: <achieved> Hz of <nominal> Hz, <misses> of <ticks> samples missed
    their deadline (<%>), worst latency <ms> ms`` from the plant's diagnostics (None:
    not a realtime plant's)."""
    try:
        achieved = float(values["achieved_rate_hz"])
        target = float(values["rate_target_hz"])
        ticks = int(values["ticks"])
        misses = int(values["deadline_misses"])
        worst = float(values["worst_latency_ms"])
    except (KeyError, ValueError):
        return None
    frac = 100.0 * misses / ticks if ticks else 0.0
    return (
        f"real time: {achieved:.1f} Hz achieved of {target:g} Hz, {misses} of {ticks} samples "
        f"missed their deadline ({frac:.1f} %), worst latency {worst:.1f} ms"
    )


def read_status(path: str | Path) -> dict[str, Any] | None:
    """The recorder's JSON status file (``status_file``), or None while unreadable."""
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))  # type: ignore[no-any-return]
    except (OSError, ValueError):
        return None


class _Progress:
    """Simulated time against the duration: tqdm on a terminal, nothing otherwise."""

    def __init__(self, total: float, enabled: bool, desc: str) -> None:
        self._bar: Any = None
        self._last = 0.0
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(
                total=round(total, 3),
                desc=desc,
                unit="s sim",
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.2f}/{total:.2f} s sim "
                "[{elapsed}<{remaining}]",
                file=sys.stderr,
                leave=True,
            )

    def update(self, sim_time: float) -> None:
        if self._bar is not None and sim_time > self._last:
            self._bar.update(round(sim_time - self._last, 3))
            self._last = sim_time

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


# --------------------------------------------------------------------------- the run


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
        Write ``report.metrics_json`` of the recorded run here (as ``simulate --json``).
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
        )
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    sf = plan.scenario
    for w in sf.warnings:
        say(f"warning: {w}")
    mode = plan.mode
    duration_s = float(sf.sections["plant"]["duration"])
    steps = sf.scenario.run.steps
    ns = plan.namespace
    nodes = plan.nodes
    bag_path.parent.mkdir(parents=True, exist_ok=True)
    child = child_env(dom, env)
    child.setdefault("ROS_LOG_DIR", str(work / "ros_log"))
    if wall_timeout is None:
        wall_timeout = max(120.0, 20.0 * duration_s) if mode == "lockstep" else duration_s + 60.0

    result = RunResult(
        exit_code=EXIT_FAILED,
        bag=bag_path,
        scenario=sf.name,
        model=sf.model,
        mode=mode,
        duration=duration_s,
        domain_id=dom,
        namespace=ns or "/",
        log_dir=work,
    )

    stop = {"signal": 0}
    procs: dict[str, NodeProcess] = {}
    restore: list[tuple[int, Any]] = []
    if threading.current_thread() is threading.main_thread():

        def on_signal(signum: int, frame: Any) -> None:
            if stop["signal"]:  # a second Ctrl-C: hurry (the recorder still closes the bag)
                for p in procs.values():
                    _signal(p, signal.SIGINT if p.name == "recorder" else signal.SIGKILL)
            stop["signal"] = signum

        for sig in (signal.SIGINT, signal.SIGTERM):
            restore.append((sig, signal.getsignal(sig)))
            signal.signal(sig, on_signal)

    show_bar = sys.stderr.isatty() if progress is None else bool(progress)
    bar = _Progress(duration_s, False, "")
    status: dict[str, Any] = {}

    def start(spec: node_table.NodeLaunch) -> NodeProcess:
        cmd = [sys.executable, "-m", spec.module, *spec.ros_args()]
        log_path = work / f"{spec.name}.log"
        log = log_path.open("wb")
        proc = subprocess.Popen(  # noqa: S603 - our own interpreter and modules
            cmd,
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=subprocess.STDOUT,
            env=spec.environment(child),
            cwd=os.getcwd(),
            preexec_fn=_preexec,  # noqa: PLW1509 - setpgid + PDEATHSIG only
        )
        return NodeProcess(spec.name, cmd, proc, log_path, log)

    def poll_status() -> None:
        st = read_status(status_path)
        if st is not None:
            status.clear()
            status.update(st)
            clock_ns = int(st.get("clock_ns", -1))
            if clock_ns < 0:  # realtime: no /clock unless realtime_clock; the sample stamps
                clock_ns = int(st.get("last_stamp_ns", -1)) if st.get("total") else -1
            if clock_ns >= 0:
                result.sim_time = clock_ns / 1e9
                bar.update(min(result.sim_time, duration_s))
        if on_poll is not None:
            on_poll(
                {
                    "pids": {n: p.pid for n, p in procs.items() if p.alive()},
                    "sim_time": result.sim_time,
                    "counts": dict(status.get("counts", {})),
                    "state": status.get("state"),
                }
            )

    def dead_node() -> NodeProcess | None:
        for p in procs.values():
            if not p.alive():
                return p
        return None

    failure = ""
    try:
        say(
            f"run {sf.name} ({sf.model}, {mode}, T = {duration_s:g} s, {steps + 1} samples) "
            f"on ROS_DOMAIN_ID={dom}, namespace {ns or '/'}; logs in {work}"
        )
        # Every process at once: each spends most of its start-up importing rclpy and
        # joining discovery, and the plant holds sample 0 until the recorder is ready
        # and the loop matched (wait_for), so nothing waits on the recorder here.
        for spec in nodes:
            procs[spec.name] = start(spec)
        bar = _Progress(duration_s, show_bar, f"{sf.name} ({mode})")
        recorder_deadline = time.monotonic() + STARTUP_TIMEOUT
        # ------------------------------------------------------------ monitor
        while not failure:
            poll_status()
            gone = dead_node()
            plant = procs.get("plant")
            if plant is not None and gone is plant and plant.proc.returncode == 0:
                break  # done
            if gone is not None:
                bar.close()
                result.failed_node = gone.name
                failure = (
                    f"node '{gone.name}' (pid {gone.pid}) {_describe_exit(gone.proc.returncode)}"
                    f" at t = {result.sim_time:.3f} s"
                )
                said = last_error(gone.log_path)
                tail = "" if said else _tail(gone.log_path)
                if said:
                    failure += f": {said}"
                    say(f"error: {failure}")
                elif tail:
                    failure_tail = "\n".join("    " + ln for ln in tail.splitlines())
                    say(f"error: {failure}; its last output:\n{failure_tail}")
                else:
                    say(f"error: {failure}")
                break
            if stop["signal"]:
                bar.close()
                result.interrupted = True
                say(
                    f"interrupted ({signal.Signals(stop['signal']).name}) at "
                    f"t = {result.sim_time:.3f} s: stopping"
                )
                break
            if time.monotonic() - t_start > wall_timeout:
                bar.close()
                failure = (
                    f"wall-time limit of {wall_timeout:g} s reached at t = {result.sim_time:.3f} s"
                )
                result.failed_node = None
                say(f"error: {failure}")
                break
            if not status_path.exists() and time.monotonic() > recorder_deadline:
                bar.close()
                result.failed_node = "recorder"
                failure = f"the recorder did not come up within {STARTUP_TIMEOUT:g} s"
                say(f"error: {failure}")
                break
            time.sleep(POLL)
    finally:
        _shutdown(procs, status_path, poll_status, say)
        bar.close()
        for signum, handler in restore:
            signal.signal(signum, handler)

    announced = failure  # said on its own "error:" line already: not repeated below
    poll_status_final = read_status(status_path) or status
    result.counts = {k: int(v) for k, v in dict(poll_status_final.get("counts", {})).items()}
    clock_ns = int(poll_status_final.get("clock_ns", -1))
    if clock_ns >= 0:
        result.sim_time = clock_ns / 1e9
    result.exit_codes = {n: p.proc.returncode for n, p in procs.items()}
    result.wall_time = time.monotonic() - t_start

    rec = procs.get("recorder")
    bag_ok = (bag_path / "metadata.yaml").is_file()
    if rec is not None and not bag_ok and bag_path.exists():
        salvaged = _salvage(bag_path, say)
        if salvaged is not None:
            result.bag = salvaged
            bag_ok = True
    if not failure and rec is not None and rec.proc.returncode != 0:
        result.failed_node = "recorder"
        failure = f"node 'recorder' (pid {rec.pid}) {_describe_exit(rec.proc.returncode)}"
    if not failure and "plant" not in procs and not result.interrupted:
        result.failed_node = "recorder"
        tail = _tail(rec.log_path) if rec is not None else ""
        failure = "the recorder did not start" + (f": {tail.splitlines()[-1]}" if tail else "")

    if failure:
        result.exit_code = EXIT_FAILED
        result.message = failure
    elif result.interrupted:
        result.exit_code = EXIT_INTERRUPTED
        result.message = f"interrupted at t = {result.sim_time:.3f} s"
    else:
        result.exit_code = EXIT_OK
        result.message = f"done: t = {result.sim_time:.3f} s"
    if not bag_ok:
        result.exit_code = EXIT_FAILED
        result.message += "; no readable bag was written"
    elif result.exit_code == EXIT_OK:
        plant_proc = procs.get("plant")
        published = _published_samples(plant_proc.log_path) if plant_proc else None
        gap = _missing_samples(  # the plant finished: it published samples 0..N
            result.bag,
            sf.model,
            sf.scenario.run.dt,
            result.counts,
            published=steps + 1 if published is None else published,
        )
        if gap is not None:
            result.exit_code = EXIT_FAILED
            result.failed_node = "recorder"
            result.message += f"; {gap}"

    if result.exit_code == EXIT_OK and json_path is not None:
        from ..analysis.report import dumps, metrics_json
        from ..bag.signals import signals_from_bag

        try:
            metrics = metrics_json(signals_from_bag(result.bag))
        except ValueError as exc:
            result.exit_code = EXIT_FAILED
            result.message += f"; no metrics for --json: {exc}"
        else:
            result.metrics = metrics
            text = dumps(metrics)
            if str(json_path) == "-":
                print(text)
            else:
                jp = Path(json_path)
                jp.parent.mkdir(parents=True, exist_ok=True)
                jp.write_text(text + "\n", encoding="utf-8")
                result.json_path = jp

    if result.exit_code in (EXIT_OK, EXIT_INTERRUPTED) and not keep_logs:
        shutil.rmtree(work, ignore_errors=True)
        result.log_dir = None
    counts = ", ".join(f"{k}: {v}" for k, v in sorted(result.counts.items()))
    head = result.message
    if announced and head.startswith(announced):
        head = "run failed" + head[len(announced) :]
    say(
        f"{head}; {sum(result.counts.values())} messages recorded ({counts}) "
        f"in {result.wall_time:.1f} s wall"
    )
    if result.log_dir is not None:
        say(f"node logs: {result.log_dir}")
    if mode == "realtime" and bag_ok:
        result.timing = plant_timing(result.bag, ns)
        line = None if result.timing is None else timing_line(result.timing)
        say(line or "real time: the plant's timing is not in the bag (no /diagnostics from it)")
    return result


_RUN_DONE = re.compile(r"run done: samples 0\.\.(\d+) published")


def _published_samples(log_path: Path) -> int | None:
    """The number of samples a finished plant says it published (its last "run done"
    log line: a ``duration`` set at run time changes it), or None without one."""
    try:
        found = _RUN_DONE.findall(log_path.read_text(encoding="utf-8", errors="replace"))
    except OSError:
        return None
    return int(found[-1]) + 1 if found else None


def _missing_samples(
    bag: Path, model: str, dt: float, counts: Mapping[str, int], published: int = 0
) -> str | None:
    """Compare the bag's measurement samples with what the plant published.

    The plant publishes every sample index 0..n−1 (log time = sample time), so a
    sample index missing below the last recorded one, or below ``published`` (the
    samples of a run the plant finished: its tail too), was published but not
    recorded (a recorder that fell behind, e.g. in real time). Returns a message, or
    None.
    """
    from ..bag import BagError, read_messages

    topic = system_for(model).measurement_topic
    names = [k for k in counts if k == "/" + topic or k.endswith("/" + topic)]
    if len(names) != 1:
        return None
    try:
        stamps = {m.timestamp_ns for m in read_messages(bag, names)}
    except BagError:
        return None
    dt_ns = round(dt * 1e9)
    expected = max(round(max(stamps) / dt_ns) + 1 if stamps else 0, int(published))
    missing = expected - len(stamps)
    if missing <= 0:
        return None
    return (
        f"the bag misses {missing} of the {expected} {topic} samples the plant published "
        "(the recorder fell behind)"
    )


def _signal(p: NodeProcess, sig: int) -> None:
    if p.alive():
        with contextlib.suppress(ProcessLookupError):
            os.kill(p.pid, sig)


def _wait(ps: Sequence[NodeProcess], timeout: float) -> None:
    deadline = time.monotonic() + timeout
    for p in ps:
        remaining = max(0.0, deadline - time.monotonic())
        with contextlib.suppress(subprocess.TimeoutExpired):
            p.proc.wait(timeout=remaining)


def _kill_stragglers(ps: Sequence[NodeProcess], say: Callable[[str], None]) -> None:
    for p in ps:
        if p.alive():
            say(f"warning: node '{p.name}' (pid {p.pid}) did not stop: SIGKILL")
            p.killed = True
            _signal(p, signal.SIGKILL)
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.proc.wait(timeout=5.0)


def _loop_count(status: Mapping[str, Any]) -> int:
    counts = status.get("counts", {})
    return sum(int(v) for k, v in counts.items() if not str(k).endswith("/diagnostics"))


class DrainWatch:
    """Step 2 of the shutdown order: has the recorder drained?

    Drained once the recorder's counts of the loop topics (``/diagnostics`` aside)
    have not changed for ``quiet`` seconds, or ``timeout`` seconds after ``start``.

    Parameters
    ----------
    start : float
        Monotonic time [s] the watch starts (the plant has exited).
    quiet, timeout : float
        [s]; default :data:`DRAIN_QUIET`, :data:`DRAIN_TIMEOUT`.
    """

    def __init__(
        self, start: float, quiet: float = DRAIN_QUIET, timeout: float = DRAIN_TIMEOUT
    ) -> None:
        self.quiet = quiet
        self.deadline = start + timeout
        self._last = -1
        self._since = start

    def update(self, status: Mapping[str, Any] | None, now: float) -> bool:
        """Feed the latest status file content (None: unreadable); True once drained."""
        n = _loop_count(status or {})
        if now >= self.deadline:
            return True
        if n != self._last:
            self._last, self._since = n, now
            return False
        return now - self._since >= self.quiet


@dataclass(frozen=True)
class StopStep:
    """What a :class:`StopSequence` asks for next.

    Attributes
    ----------
    action : {"signal", "drain", "shutdown"}
        ``signal``: send SIGINT to :attr:`nodes`; ``drain``: wait until the recorder
        has drained (:class:`DrainWatch`), then call :meth:`StopSequence.drained`;
        ``shutdown``: everything has exited, the run is over (:attr:`reason`).
    nodes : tuple of str
    reason : str
        One line: ``run done`` or which node failed.
    """

    action: str
    nodes: tuple[str, ...] = ()
    reason: str = ""


class StopSequence:
    """The shutdown order of :func:`run_system` as a state machine fed by process exits.

    For launchers that react to events (the launch file's ``OnProcessExit``
    handlers) instead of polling: the first exit starts the order (the plant exiting
    with 0 is the end of the run; any other exit a failure), and every further exit,
    and the end of the drain, yields the next steps: SIGINT the plant if it still
    runs; drain the recorder; SIGINT observer and controller; SIGINT the recorder
    (it closes the bag); ``shutdown`` once all have exited. Each node is signalled
    once.

    Parameters
    ----------
    names : sequence of str
        The nodes started (:func:`ums_control.system.nodes.system_nodes` names).
    """

    PLANT = "plant"
    RECORDER = "recorder"

    def __init__(self, names: Sequence[str]) -> None:
        self.alive = set(names)
        self.reason = ""
        self.failed_node: str | None = None
        self.stopping = False
        self._signalled: set[str] = set()
        self._drain = "pending"
        self._finished = False

    @property
    def finished(self) -> bool:
        """The ``shutdown`` step was given."""
        return self._finished

    def exited(self, name: str, returncode: int | None) -> list[StopStep]:
        """Node ``name`` exited with ``returncode``: the next steps."""
        self.alive.discard(name)
        if not self.stopping:
            self.stopping = True
            if name == self.PLANT and returncode == 0:
                self.reason = "run done"
            else:
                self.failed_node = name
                self.reason = f"node '{name}' {_describe_exit(returncode)}"
        return self._next()

    def drained(self) -> list[StopStep]:
        """The recorder has drained (after a ``drain`` step)."""
        self._drain = "done"
        return self._next()

    def _signal(self, names: Sequence[str]) -> list[StopStep]:
        todo = tuple(n for n in names if n not in self._signalled)
        self._signalled.update(todo)
        return [StopStep("signal", todo)] if todo else []

    def _next(self) -> list[StopStep]:
        if not self.stopping or self._finished:
            return []
        if self.PLANT in self.alive:
            return self._signal([self.PLANT])
        if self._drain == "pending":
            if self.RECORDER in self.alive:
                self._drain = "running"
                return [StopStep("drain")]
            self._drain = "done"
        if self._drain == "running":
            return []
        loop = sorted(
            (n for n in self.alive if n not in (self.PLANT, self.RECORDER)),
            key=lambda n: (n != "observer", n),
        )
        if loop:
            return self._signal(loop)
        if self.RECORDER in self.alive:
            return self._signal([self.RECORDER])
        self._finished = True
        return [StopStep("shutdown", reason=self.reason)]


def _shutdown(
    procs: Mapping[str, NodeProcess],
    status_path: Path,
    poll: Callable[[], None],
    say: Callable[[str], None],
) -> None:
    """Stop everything in the documented order (module docstring)."""
    try:
        plant = procs.get("plant")
        if plant is not None and plant.alive():
            _signal(plant, signal.SIGINT)
            _wait([plant], NODE_STOP_TIMEOUT)
            _kill_stragglers([plant], say)
        rec = procs.get("recorder")
        if rec is not None and rec.alive():
            watch = DrainWatch(time.monotonic())
            while rec.alive():
                poll()
                if watch.update(read_status(status_path), time.monotonic()):
                    break
                time.sleep(POLL)
        others = [p for n, p in procs.items() if n not in ("plant", "recorder")]
        others.sort(key=lambda p: 0 if p.name == "observer" else 1)
        for p in others:
            _signal(p, signal.SIGINT)
        _wait(others, NODE_STOP_TIMEOUT)
        _kill_stragglers(others, say)
        if rec is not None and rec.alive():
            _signal(rec, signal.SIGINT)
            _wait([rec], RECORDER_STOP_TIMEOUT)
            _kill_stragglers([rec], say)
    finally:
        for p in procs.values():
            if p.alive():  # pragma: no cover - last resort
                _signal(p, signal.SIGKILL)
                with contextlib.suppress(subprocess.TimeoutExpired):
                    p.proc.wait(timeout=5.0)
            with contextlib.suppress(Exception):
                p.log.close()


def _salvage(bag: Path, say: Callable[[str], None]) -> Path | None:
    """Recover an unfinished bag (recorder killed) into ``<bag>_recovered``."""
    from ..bag import BagError, recover_mcap

    dst = bag.with_name(bag.name + "_recovered")
    try:
        n = recover_mcap(bag, dst)
    except BagError as exc:
        say(f"error: the bag {bag} is unfinished and cannot be recovered: {exc}")
        return None
    say(f"warning: the recorder did not close {bag}; {n} messages recovered into {dst}")
    return dst


__all__ = [
    "DrainWatch",
    "EXIT_FAILED",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_USAGE",
    "RunResult",
    "StopSequence",
    "StopStep",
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
