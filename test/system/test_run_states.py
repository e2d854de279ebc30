"""The states of ``ums-control run`` driven with fake node processes: no ROS, no children.

:class:`ums_control.system.run_states.SystemRun` takes its process starter, its stop
order, its clock and its sleep as parameters; here the processes are scripted objects
that "exit" at a given fake time, the recorder's status file is written by the fake
recorder, and the clock advances by each sleep. Each case checks the transitions the
run went through, its exit code and its message.
"""

from __future__ import annotations

import json
import signal
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from ums_control.system.run_report import RunResult
from ums_control.system.run_states import (
    STARTUP_TIMEOUT,
    RunSetup,
    RunState,
    SystemRun,
    Transition,
)

S = RunState
NAMES = ("recorder", "controller", "observer", "plant")


@dataclass
class FakePopen:
    """The ``proc`` of a fake node: ``returncode`` once its exit time has come."""

    clock: Callable[[], float]
    exit_at: float | None
    code: int
    returncode: int | None = None
    pid: int = 0

    def poll(self) -> int | None:
        if self.returncode is None and self.exit_at is not None and self.clock() >= self.exit_at:
            self.returncode = self.code
        return self.returncode


@dataclass
class FakeNode:
    """What :class:`~ums_control.system.processes.NodeProcess` offers the states."""

    name: str
    proc: FakePopen
    log_path: Path
    log: Any = None
    cmd: list[str] = field(default_factory=list)
    killed: bool = False

    @property
    def pid(self) -> int:
        return 4_000_000 + NAMES.index(self.name)  # never a real process: nothing is signalled

    def alive(self) -> bool:
        return self.proc.poll() is None


@dataclass
class Spec:
    name: str


class World:
    """A fake clock, fake processes and a fake recorder writing its status file."""

    def __init__(
        self,
        tmp: Path,
        exits: Mapping[str, tuple[float | None, int]],
        recorder_up_at: float | None = 0.2,
        signal_at: float | None = None,
        recorded: int = 101,
    ) -> None:
        self.now = 0.0
        self.recorded = recorded  # samples 0..100 of the 1 s run at 100 Hz: all of them
        self.tmp = tmp
        self.exits = exits
        self.recorder_up_at = recorder_up_at
        self.signal_at = signal_at
        self.status_path = tmp / "recorder_status.json"
        self.bag = tmp / "bag"
        self.stopped: list[str] = []
        self.run: SystemRun | None = None

    def clock(self) -> float:
        return self.now

    def sleep(self, dt: float) -> None:
        self.now += dt
        if self.recorder_up_at is not None and self.now >= self.recorder_up_at:
            if not self.status_path.exists():
                self.bag.mkdir()
                (self.bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
            self.status_path.write_text(
                json.dumps(
                    {
                        "counts": {"/odom": min(int(self.now * 100) + 1, self.recorded)},
                        "clock_ns": -1,
                    }
                )
            )
        if self.signal_at is not None and self.now >= self.signal_at and self.run is not None:
            self.run.on_signal(signal.SIGINT, None)
            self.signal_at = None

    def start(self, spec: Any, work: Path, child: Mapping[str, str]) -> Any:
        exit_at, code = self.exits.get(spec.name, (None, 0))
        log = work / f"{spec.name}.log"
        log.write_text(f"[ERROR] [1.0] [{spec.name}]: fake failure\n" if code else "")
        return FakeNode(spec.name, FakePopen(self.clock, exit_at, code), log)

    def stop(
        self,
        procs: Mapping[str, Any],
        status_path: Path,
        poll: Callable[[], None],
        say: Callable[[str], None],
    ) -> None:
        """The stop order, faked: every node still running exits with 0, in order."""
        for name in ("plant", "observer", "controller", "recorder"):
            p = procs.get(name)
            if p is not None and p.alive():
                p.proc.returncode = 0
                self.stopped.append(name)

    def system_run(self, wall_timeout: float = 100.0) -> tuple[SystemRun, list[str]]:
        said: list[str] = []
        setup = RunSetup(
            name="fake",
            model="usv",
            mode="lockstep",
            duration=1.0,
            steps=100,
            dt=0.01,
            namespace="",
            nodes=[Spec(n) for n in NAMES],  # type: ignore[misc]
            work=self.tmp,
            status_path=self.status_path,
            child={},
            t_start=0.0,
            wall_timeout=wall_timeout,
            keep_logs=True,
        )
        result = RunResult(
            exit_code=1,
            bag=self.bag,
            scenario="fake",
            model="usv",
            mode="lockstep",
            duration=1.0,
            domain_id=0,
            namespace="/",
        )
        run = SystemRun(
            setup,
            result,
            said.append,
            start=self.start,
            stop=self.stop,
            clock=self.clock,
            sleep=self.sleep,
        )
        self.run = run
        return run, said


def path(transitions: list[Transition]) -> list[tuple[RunState, RunState]]:
    return [(t.source, t.target) for t in transitions]


HAPPY = [
    (S.STARTING, S.WAITING_FOR_RECORDER),
    (S.WAITING_FOR_RECORDER, S.RUNNING),
    (S.RUNNING, S.STOPPING),
    (S.STOPPING, S.FINALISING),
    (S.FINALISING, S.DONE),
]


def test_a_finished_run_goes_through_every_state(tmp_path: Path) -> None:
    world = World(tmp_path, {"plant": (1.0, 0)})
    run, said = world.system_run()
    result = run.run()
    assert path(run.transitions) == HAPPY
    assert run.transitions[2].why == "the plant is done"
    assert result.exit_code == 0, result.message
    assert result.message == "done: t = 0.000 s"
    assert world.stopped == ["observer", "controller", "recorder"]
    assert result.exit_codes == {n: 0 for n in NAMES}
    assert said[0].startswith("run fake (usv, lockstep, T = 1 s, 101 samples)")


def test_a_node_that_dies_stops_the_run_from_running(tmp_path: Path) -> None:
    world = World(tmp_path, {"controller": (0.5, 3)})
    run, said = world.system_run()
    result = run.run()
    assert path(run.transitions) == HAPPY
    assert run.transitions[2].why == "node 'controller' exited"
    assert result.exit_code == 1
    assert result.failed_node == "controller"
    assert result.message.startswith("node 'controller' (pid 4000001) exited with code 3")
    assert result.message.endswith(": fake failure")
    assert world.stopped == ["plant", "observer", "recorder"]
    assert said[-1].startswith("run failed; ")  # not repeated: said on its "error:" line


def test_a_recorder_that_never_comes_up_ends_the_wait(tmp_path: Path) -> None:
    world = World(tmp_path, {}, recorder_up_at=None)
    run, _ = world.system_run()
    result = run.run()
    assert path(run.transitions) == [
        (S.STARTING, S.WAITING_FOR_RECORDER),
        (S.WAITING_FOR_RECORDER, S.STOPPING),
        (S.STOPPING, S.FINALISING),
        (S.FINALISING, S.DONE),
    ]
    assert world.now > STARTUP_TIMEOUT
    assert result.failed_node == "recorder"
    assert result.message == (
        f"the recorder did not come up within {STARTUP_TIMEOUT:g} s; no readable bag was written"
    )


def test_an_interrupt_stops_a_running_system_with_130(tmp_path: Path) -> None:
    world = World(tmp_path, {}, signal_at=0.5)
    run, said = world.system_run()
    result = run.run()
    assert path(run.transitions) == HAPPY
    assert run.transitions[2].why == "interrupted"
    assert result.exit_code == 130 and result.interrupted
    assert any(s.startswith("interrupted (SIGINT) at t = ") for s in said)
    assert world.stopped == ["plant", "observer", "controller", "recorder"]


def test_the_wall_time_limit_stops_the_run(tmp_path: Path) -> None:
    world = World(tmp_path, {})
    run, _ = world.system_run(wall_timeout=2.0)
    result = run.run()
    assert path(run.transitions) == HAPPY
    assert run.transitions[2].why == "wall-time limit"
    assert result.exit_code == 1 and result.failed_node is None
    assert result.message.startswith("wall-time limit of 2 s reached")


def test_a_state_that_raises_still_stops_every_node(tmp_path: Path) -> None:
    world = World(tmp_path, {})

    def boom(_: float) -> None:
        raise KeyboardInterrupt

    run, _ = world.system_run()
    run._sleep = boom
    with pytest.raises(KeyboardInterrupt):
        run.run()
    assert path(run.transitions) == [
        (S.STARTING, S.WAITING_FOR_RECORDER),
        (S.WAITING_FOR_RECORDER, S.STOPPING),
    ]
    assert run.transitions[-1].why == "KeyboardInterrupt raised"
    assert world.stopped == ["plant", "observer", "controller", "recorder"]


def test_a_finished_lockstep_run_whose_bag_is_short_of_samples_fails(tmp_path: Path) -> None:
    """The recorder got 90 of the 101 odom samples the plant published: exit 1, named."""
    world = World(tmp_path, {"plant": (1.0, 0)}, recorded=90)
    run, said = world.system_run()
    result = run.run()
    assert result.exit_code == 1
    assert result.failed_node == "recorder"
    assert "90 of the 101" in result.message and "fell behind" in result.message
