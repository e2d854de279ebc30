"""The states of ``ums-control run`` (:func:`ums_control.system.launcher.run_system`).

A run moves through five states, one method each, and records every transition
(:attr:`SystemRun.transitions`, also logged at DEBUG level on this module's logger)::

    starting ──> waiting_for_recorder ──> running ──> stopping ──> finalising ──> done
                          │                                ^
                          └───── the run ends ─────────────┘

* ``starting``: every node process at once (:func:`.processes.start_process`);
* ``waiting_for_recorder``: until the recorder has written its status file (it has
  matched every publisher; the plant's ``wait_for`` holds sample 0 until then), at
  most :data:`STARTUP_TIMEOUT` s;
* ``running``: the recorder's status polled every :data:`.stopping.POLL` s, until the
  plant has exited with 0 (done), a node has died, a SIGINT/SIGTERM has come or the
  wall-time limit is reached; either watching state ends the run the same ways;
* ``stopping``: the documented stop order (:func:`.stopping.shutdown`), also when a
  state raised (then the exception goes on after it);
* ``finalising``: the :class:`~.run_report.RunResult` (counts, exit codes, the bag
  salvaged or checked for missing samples, ``--json``, the summary line).

The process starter, the stop order, the clock and the sleep are parameters of
:class:`SystemRun`, so a test drives the states with fake processes and no ROS.
"""

from __future__ import annotations

import enum
import logging
import shutil
import signal
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

from . import nodes as node_table
from .processes import NodeProcess, describe_exit, last_error, log_tail, signal_node
from .run_report import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    Progress,
    RunResult,
    missing_samples,
    plant_timing,
    published_samples,
    read_status,
    salvage,
    short_loop_topics,
    timing_line,
)
from .stopping import POLL, shutdown

STARTUP_TIMEOUT = 60.0
"""Seconds for the recorder to come up and the plant to reach sample 0."""

_LOG = logging.getLogger(__name__)


class RunState(enum.Enum):
    """A state of :class:`SystemRun`."""

    STARTING = "starting"
    WAITING_FOR_RECORDER = "waiting_for_recorder"
    RUNNING = "running"
    STOPPING = "stopping"
    FINALISING = "finalising"
    DONE = "done"


_WATCHING = (RunState.STARTING, RunState.WAITING_FOR_RECORDER, RunState.RUNNING)


class Transition(NamedTuple):
    """One step of a run: ``source`` → ``target`` and why (one line)."""

    source: RunState
    target: RunState
    why: str


@dataclass(frozen=True)
class RunSetup:
    """What :class:`SystemRun` needs of a prepared run (:func:`.nodes.prepare_run`).

    Attributes
    ----------
    name, model, mode : str
        Scenario name, model, ``lockstep`` or ``realtime``.
    duration : float
        Simulated time T [s].
    steps : int
        Samples after sample 0 (the plant publishes ``steps + 1``).
    dt : float
        Sample period [s].
    namespace : str
        Namespace of every node ("" for none).
    nodes : sequence of NodeLaunch
        The processes to start, in order.
    work : Path
        The work directory (node logs, status file).
    status_path : Path
        The recorder's JSON status file.
    child : mapping
        Environment of every node process.
    t_start : float
        Monotonic time [s] the run was asked for.
    wall_timeout : float
        Wall-time limit [s] from ``t_start``.
    show_bar : bool
        A tqdm progress bar on stderr.
    json_path : path or None
        ``--json`` output (``-``: stdout).
    keep_logs : bool
        Keep the work directory after a clean or interrupted run.
    """

    name: str
    model: str
    mode: str
    duration: float
    steps: int
    dt: float
    namespace: str
    nodes: Sequence[node_table.NodeLaunch]
    work: Path
    status_path: Path
    child: Mapping[str, str]
    t_start: float
    wall_timeout: float
    show_bar: bool = False
    json_path: str | Path | None = None
    keep_logs: bool = False


Starter = Callable[[node_table.NodeLaunch, Path, Mapping[str, str]], NodeProcess]
Stopper = Callable[
    [Mapping[str, NodeProcess], Path, Callable[[], None], Callable[[str], None]], None
]


class SystemRun:
    """One run of :func:`~ums_control.system.launcher.run_system` as a state machine.

    Parameters
    ----------
    setup : RunSetup
    result : RunResult
        Filled in as the run goes (returned by :meth:`run`).
    say : callable
        Writes one line for the user (stderr).
    start : callable
        ``(spec, work, child_env) -> NodeProcess`` (:func:`.processes.start_process`).
    stop : callable
        ``(procs, status_path, poll, say)``: the stop order (:func:`.stopping.shutdown`).
    on_poll : callable, optional
        See :func:`~ums_control.system.launcher.run_system`.
    clock, sleep : callable
        Monotonic time [s] and a sleep [s].
    """

    def __init__(
        self,
        setup: RunSetup,
        result: RunResult,
        say: Callable[[str], None],
        *,
        start: Starter,
        stop: Stopper = shutdown,
        on_poll: Callable[[dict[str, Any]], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.setup = setup
        self.result = result
        self.say = say
        self._start = start
        self._stop = stop
        self._on_poll = on_poll
        self._clock = clock
        self._sleep = sleep
        self.procs: dict[str, NodeProcess] = {}
        self.status: dict[str, Any] = {}
        self.transitions: list[Transition] = []
        self.signal = 0
        self.failure = ""
        self._bar = Progress(setup.duration, False, "")
        self._recorder_deadline = 0.0
        self._restore: list[tuple[int, Any]] = []

    # ----------------------------------------------------------------------- the driver

    def run(self) -> RunResult:
        """Every state in turn; the result (stopping also runs when a state raises)."""
        self._install_signals()
        state = RunState.STARTING
        try:
            try:
                while state in _WATCHING:
                    state = self._move(state, *self._watch_step(state))
            except BaseException as exc:
                self._move(state, RunState.STOPPING, f"{type(exc).__name__} raised")
                raise
            finally:
                self._stopping()
        finally:
            self._restore_signals()
        state = self._move(state, RunState.FINALISING, "every node exited")
        self._finalising()
        self._move(state, RunState.DONE, f"exit code {self.result.exit_code}")
        return self.result

    def _move(self, source: RunState, target: RunState, why: str) -> RunState:
        if target is not source:
            self.transitions.append(Transition(source, target, why))
            _LOG.debug("run %s: %s -> %s (%s)", self.setup.name, source.value, target.value, why)
        return target

    def _watch_step(self, state: RunState) -> tuple[RunState, str]:
        if state is RunState.STARTING:
            return self._starting()
        return self._watching(waiting=state is RunState.WAITING_FOR_RECORDER)

    # ----------------------------------------------------------------------- the states

    def _starting(self) -> tuple[RunState, str]:
        s = self.setup
        self.say(
            f"run {s.name} ({s.model}, {s.mode}, T = {s.duration:g} s, {s.steps + 1} samples) "
            f"on ROS_DOMAIN_ID={self.result.domain_id}, namespace {s.namespace or '/'}; "
            f"logs in {s.work}"
        )
        # Every process at once: each spends most of its start-up importing rclpy and
        # joining discovery, and the plant holds sample 0 until the recorder is ready
        # and the loop matched (wait_for), so nothing waits on the recorder here.
        for spec in s.nodes:
            self.procs[spec.name] = self._start(spec, s.work, s.child)
        self._bar = Progress(s.duration, s.show_bar, f"{s.name} ({s.mode})")
        self._recorder_deadline = self._clock() + STARTUP_TIMEOUT
        return RunState.WAITING_FOR_RECORDER, f"{len(self.procs)} processes started"

    def _watching(self, waiting: bool) -> tuple[RunState, str]:
        """One poll of ``waiting_for_recorder`` or ``running``: the next state."""
        here = RunState.WAITING_FOR_RECORDER if waiting else RunState.RUNNING
        self.poll_status()
        gone = self._dead_node()
        plant = self.procs.get("plant")
        if plant is not None and gone is plant and plant.proc.returncode == 0:
            return RunState.STOPPING, "the plant is done"
        if gone is not None:
            self._node_died(gone)
            return RunState.STOPPING, f"node '{gone.name}' exited"
        if self.signal:
            self._bar.close()
            self.result.interrupted = True
            self.say(
                f"interrupted ({signal.Signals(self.signal).name}) at "
                f"t = {self.result.sim_time:.3f} s: stopping"
            )
            return RunState.STOPPING, "interrupted"
        if self._clock() - self.setup.t_start > self.setup.wall_timeout:
            self._fail(
                None,
                f"wall-time limit of {self.setup.wall_timeout:g} s reached at "
                f"t = {self.result.sim_time:.3f} s",
            )
            return RunState.STOPPING, "wall-time limit"
        recorder_up = self.setup.status_path.exists()
        if waiting and not recorder_up and self._clock() > self._recorder_deadline:
            self._fail("recorder", f"the recorder did not come up within {STARTUP_TIMEOUT:g} s")
            return RunState.STOPPING, "the recorder did not come up"
        self._sleep(POLL)
        if waiting and recorder_up:
            return RunState.RUNNING, "the recorder is up"
        return here, ""

    def _stopping(self) -> None:
        try:
            self._stop(self.procs, self.setup.status_path, self.poll_status, self.say)
        finally:
            self._bar.close()

    def _finalising(self) -> None:
        s, result = self.setup, self.result
        announced = self.failure  # said on its own "error:" line already: not repeated below
        failure = self.failure
        final = read_status(s.status_path) or self.status
        result.counts = {k: int(v) for k, v in dict(final.get("counts", {})).items()}
        clock_ns = int(final.get("clock_ns", -1))
        if clock_ns >= 0:
            result.sim_time = clock_ns / 1e9
        result.exit_codes = {n: p.proc.returncode for n, p in self.procs.items()}
        result.wall_time = self._clock() - s.t_start

        rec = self.procs.get("recorder")
        bag_ok = (result.bag / "metadata.yaml").is_file()
        if rec is not None and not bag_ok and result.bag.exists():
            salvaged = salvage(result.bag, self.say)
            if salvaged is not None:
                result.bag = salvaged
                bag_ok = True
        if not failure and rec is not None and rec.proc.returncode != 0:
            result.failed_node = "recorder"
            failure = f"node 'recorder' (pid {rec.pid}) {describe_exit(rec.proc.returncode)}"
        if not failure and "plant" not in self.procs and not result.interrupted:
            result.failed_node = "recorder"
            tail = log_tail(rec.log_path) if rec is not None else ""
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
            self._check_samples()
        if result.exit_code == EXIT_OK and s.json_path is not None:
            self._write_json(s.json_path)
        if result.exit_code in (EXIT_OK, EXIT_INTERRUPTED) and not s.keep_logs:
            shutil.rmtree(s.work, ignore_errors=True)
            result.log_dir = None
        self._summary(announced, bag_ok)

    # ----------------------------------------------------------------------- the parts

    def poll_status(self) -> None:
        """Read the recorder's status file: simulated time, the bar, ``on_poll``."""
        st = read_status(self.setup.status_path)
        if st is not None:
            self.status.clear()
            self.status.update(st)
            clock_ns = int(st.get("clock_ns", -1))
            if clock_ns < 0:  # realtime: no /clock unless realtime_clock; the sample stamps
                clock_ns = int(st.get("last_stamp_ns", -1)) if st.get("total") else -1
            if clock_ns >= 0:
                self.result.sim_time = clock_ns / 1e9
                self._bar.update(min(self.result.sim_time, self.setup.duration))
        if self._on_poll is not None:
            self._on_poll(
                {
                    "pids": {n: p.pid for n, p in self.procs.items() if p.alive()},
                    "sim_time": self.result.sim_time,
                    "counts": dict(self.status.get("counts", {})),
                    "state": self.status.get("state"),
                }
            )

    def on_signal(self, signum: int, frame: Any) -> None:
        """SIGINT/SIGTERM: stop in order; a second one hurries (the recorder still closes
        the bag)."""
        if self.signal:
            for p in self.procs.values():
                signal_node(p, signal.SIGINT if p.name == "recorder" else signal.SIGKILL)
        self.signal = signum

    def _install_signals(self) -> None:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._restore.append((sig, signal.getsignal(sig)))
                signal.signal(sig, self.on_signal)

    def _restore_signals(self) -> None:
        for signum, handler in self._restore:
            signal.signal(signum, handler)
        self._restore.clear()

    def _dead_node(self) -> NodeProcess | None:
        for p in self.procs.values():
            if not p.alive():
                return p
        return None

    def _fail(self, node: str | None, failure: str) -> None:
        self._bar.close()
        self.result.failed_node = node
        self.failure = failure
        self.say(f"error: {failure}")

    def _node_died(self, gone: NodeProcess) -> None:
        self._bar.close()
        self.result.failed_node = gone.name
        failure = (
            f"node '{gone.name}' (pid {gone.pid}) {describe_exit(gone.proc.returncode)}"
            f" at t = {self.result.sim_time:.3f} s"
        )
        said = last_error(gone.log_path)
        tail = "" if said else log_tail(gone.log_path)
        if said:
            failure += f": {said}"
            self.say(f"error: {failure}")
        elif tail:
            failure_tail = "\n".join("    " + ln for ln in tail.splitlines())
            self.say(f"error: {failure}; its last output:\n{failure_tail}")
        else:
            self.say(f"error: {failure}")
        self.failure = failure

    def _check_samples(self) -> None:
        """A finished run: does the bag hold every sample the plant published?"""
        s, result = self.setup, self.result
        plant_proc = self.procs.get("plant")
        published = published_samples(plant_proc.log_path) if plant_proc else None
        gap = missing_samples(  # the plant finished: it published samples 0..N
            result.bag,
            s.model,
            s.dt,
            result.counts,
            published=s.steps + 1 if published is None else published,
        )
        if gap is None and s.mode == "lockstep":
            gap = short_loop_topics(s.model, result.counts, published or s.steps + 1)
        if gap is not None:
            result.exit_code = EXIT_FAILED
            result.failed_node = "recorder"
            result.message += f"; {gap}"

    def _write_json(self, json_path: str | Path) -> None:
        from ..analysis.run_json import dumps, metrics_json
        from ..bag.signals import signals_from_bag

        result = self.result
        try:
            metrics = metrics_json(signals_from_bag(result.bag))
        except ValueError as exc:
            result.exit_code = EXIT_FAILED
            result.message += f"; no metrics for --json: {exc}"
            return
        result.metrics = metrics
        text = dumps(metrics)
        if str(json_path) == "-":
            print(text)
        else:
            jp = Path(json_path)
            jp.parent.mkdir(parents=True, exist_ok=True)
            jp.write_text(text + "\n", encoding="utf-8")
            result.json_path = jp

    def _summary(self, announced: str, bag_ok: bool) -> None:
        result = self.result
        counts = ", ".join(f"{k}: {v}" for k, v in sorted(result.counts.items()))
        head = result.message
        if announced and head.startswith(announced):
            head = "run failed" + head[len(announced) :]
        self.say(
            f"{head}; {sum(result.counts.values())} messages recorded ({counts}) "
            f"in {result.wall_time:.1f} s wall"
        )
        if result.log_dir is not None:
            self.say(f"node logs: {result.log_dir}")
        if self.setup.mode == "realtime" and bag_ok:
            result.timing = plant_timing(result.bag, self.setup.namespace)
            line = None if result.timing is None else timing_line(result.timing)
            self.say(
                line or "real time: the plant's timing is not in the bag (no /diagnostics from it)"
            )


__all__ = ["STARTUP_TIMEOUT", "RunSetup", "RunState", "SystemRun", "Transition"]
