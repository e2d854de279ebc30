"""The stop order of a run: the plant, the recorder's drain, the loop, the recorder.

1. plant: exits by itself when done (``exit_on_done``), else SIGINT;
2. recorder drained (:class:`DrainWatch`): in lock-step, once it has every sample the
   plant said it published on each loop topic (:func:`drain_targets`; the loop's writers
   are still there to repeat what it missed); else its counts (``/diagnostics`` aside)
   unchanged for :data:`DRAIN_QUIET` s;
3. SIGINT observer and controller, wait (:data:`NODE_STOP_TIMEOUT`), SIGKILL stragglers;
4. SIGINT recorder: it drains once more and closes the bag; wait
   (:data:`RECORDER_STOP_TIMEOUT`), SIGKILL if it hangs.

:func:`shutdown` does it by polling (:func:`ums_control.system.launcher.run_system`);
:class:`StopSequence` is the same order as a state machine fed by process exits (the
launch file ``launch/ums_control.launch.py``).
"""

from __future__ import annotations

import contextlib
import signal
import subprocess
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..systems import registered, system_for
from .processes import NodeProcess, describe_exit, kill_stragglers, signal_node, wait_all
from .run_report import published_samples, read_status

NODE_STOP_TIMEOUT = 5.0
RECORDER_STOP_TIMEOUT = 30.0
DRAIN_QUIET = 0.5
DRAIN_TIMEOUT = 10.0
POLL = 0.05


def _loop_count(status: Mapping[str, Any]) -> int:
    counts = status.get("counts", {})
    return sum(int(v) for k, v in counts.items() if not str(k).endswith("/diagnostics"))


class DrainWatch:
    """Step 2 of the shutdown order: has the recorder drained?

    With ``targets`` (recorded topic → samples, :func:`drain_targets`): drained once
    the recorder's count of every one of them reached its target, or ``timeout``
    seconds after ``start``; a quiet recorder short of them is still catching up.
    Without: once the recorder's counts of the loop topics (``/diagnostics`` aside)
    have not changed for ``quiet`` seconds, or ``timeout`` seconds after ``start``.

    Why targets: a recorder stalled across the end of a lock-step run (SIGSTOP until
    the plant's last sample) resumed with ~2,000 samples per topic to be repeated by
    the writers; its counts could stand still for the quiet time meanwhile, the
    observer and controller were then stopped, and their writers left with what the
    recorder had not yet got: ``test_a_recorder_stalled_at_the_end_loses_nothing``
    lost 1,999 of 4,001 estimates in 1 of 5 fresh-clone runs (docs/reliability.md).

    Parameters
    ----------
    start : float
        Monotonic time [s] the watch starts (the plant has exited).
    quiet, timeout : float
        [s]; default :data:`DRAIN_QUIET`, :data:`DRAIN_TIMEOUT`.
    targets : mapping of str to int, optional
        Samples each recorded topic must reach.
    """

    def __init__(
        self,
        start: float,
        quiet: float = DRAIN_QUIET,
        timeout: float = DRAIN_TIMEOUT,
        targets: Mapping[str, int] | None = None,
    ) -> None:
        self.quiet = quiet
        self.deadline = start + timeout
        self.targets = dict(targets or {})
        self._last = -1
        self._since = start

    def update(self, status: Mapping[str, Any] | None, now: float) -> bool:
        """Feed the latest status file content (None: unreadable); True once drained."""
        if now >= self.deadline:
            return True
        if self.targets:
            counts = (status or {}).get("counts", {})
            return all(int(counts.get(t, 0)) >= n for t, n in self.targets.items())
        n = _loop_count(status or {})
        if n != self._last:
            self._last, self._since = n, now
            return False
        return now - self._since >= self.quiet


def drain_targets(plant: NodeProcess | None, status: Mapping[str, Any] | None) -> dict[str, int]:
    """What a drained recorder holds after a finished lock-step run (for :class:`DrainWatch`).

    The plant exited with 0 and logged "run done: samples 0..N published", and the
    run is lock-step (the recorder has ``/clock`` samples): each of the system's
    lock-step loop topics (:attr:`.SystemDescription.lockstep_waits`) then carries
    one message per sample, N + 1 (at least: a start-up re-send of sample 0 adds one).
    Empty otherwise (a failed plant, real time: the quiet rule).
    """
    if plant is None or plant.proc.poll() != 0 or not status:
        return {}
    published = published_samples(plant.log_path)
    model = str(status.get("model", ""))
    counts = status.get("counts", {})
    if published is None or model not in registered():
        return {}
    if not any(str(k).endswith("/clock") and int(v) > 0 for k, v in counts.items()):
        return {}
    out: dict[str, int] = {}
    for topic, _, _ in system_for(model).lockstep_waits:
        names = [str(k) for k in counts if k == "/" + topic or str(k).endswith("/" + topic)]
        if len(names) == 1:
            out[names[0]] = published
    return out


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
                self.reason = f"node '{name}' {describe_exit(returncode)}"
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


def shutdown(
    procs: Mapping[str, NodeProcess],
    status_path: Path,
    poll: Callable[[], None],
    say: Callable[[str], None],
) -> None:
    """Stop everything in the documented order (module docstring)."""
    try:
        plant = procs.get("plant")
        if plant is not None and plant.alive():
            signal_node(plant, signal.SIGINT)
            wait_all([plant], NODE_STOP_TIMEOUT)
            kill_stragglers([plant], say)
        rec = procs.get("recorder")
        if rec is not None and rec.alive():
            watch = DrainWatch(
                time.monotonic(), targets=drain_targets(plant, read_status(status_path))
            )
            while rec.alive():
                poll()
                if watch.update(read_status(status_path), time.monotonic()):
                    break
                time.sleep(POLL)
        others = [p for n, p in procs.items() if n not in ("plant", "recorder")]
        others.sort(key=lambda p: 0 if p.name == "observer" else 1)
        for p in others:
            signal_node(p, signal.SIGINT)
        wait_all(others, NODE_STOP_TIMEOUT)
        kill_stragglers(others, say)
        if rec is not None and rec.alive():
            signal_node(rec, signal.SIGINT)
            wait_all([rec], RECORDER_STOP_TIMEOUT)
            kill_stragglers([rec], say)
    finally:
        for p in procs.values():
            if p.alive():  # pragma: no cover - last resort
                signal_node(p, signal.SIGKILL)
                with contextlib.suppress(subprocess.TimeoutExpired):
                    p.proc.wait(timeout=5.0)
            with contextlib.suppress(Exception):
                p.log.close()
