"""What a run leaves: its :class:`RunResult`, and what the launcher reads to make it.

The recorder's JSON status file (:func:`read_status`) and the progress bar fed from it
(:class:`Progress`); at the end, the plant's "run done" line
(:func:`published_samples`), the samples the bag misses (:func:`missing_samples`),
an unfinished bag salvaged (:func:`salvage`), and a realtime run's timing line
(:func:`plant_timing`, :func:`timing_line`).
"""

from __future__ import annotations

import json
import re
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import interface as itf
from ..systems import system_for

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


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
        ``run_json.metrics_json`` of the bag when asked (``json_path``).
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


def read_status(path: str | Path) -> dict[str, Any] | None:
    """The recorder's JSON status file (``status_file``), or None while unreadable."""
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))  # type: ignore[no-any-return]
    except (OSError, ValueError):
        return None


class Progress:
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


_RUN_DONE = re.compile(r"run done: samples 0\.\.(\d+) published")


def published_samples(log_path: Path) -> int | None:
    """The number of samples a finished plant says it published (its last "run done"
    log line: a ``duration`` set at run time changes it), or None without one."""
    try:
        found = _RUN_DONE.findall(log_path.read_text(encoding="utf-8", errors="replace"))
    except OSError:
        return None
    return int(found[-1]) + 1 if found else None


def missing_samples(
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


def short_loop_topics(model: str, counts: Mapping[str, int], published: int) -> str | None:
    """A finished lock-step run: the loop topics with fewer messages than samples.

    In lock-step each of the system's loop topics (:attr:`.SystemDescription.lockstep_waits`:
    measurement, estimate, command) carries one message per sample the plant published;
    a recorder that did not get an observer's or controller's backlog before the
    writer left (a stall across the end of the run) misses some, which the
    measurement check alone (:func:`missing_samples`) did not see: such a bag missing
    1,999 of 4,001 estimates ended with exit 0. Returns a message, or None.
    """
    short = []
    for topic, _, _ in system_for(model).lockstep_waits:
        names = [k for k in counts if k == "/" + topic or k.endswith("/" + topic)]
        if len(names) == 1 and counts[names[0]] < published:
            short.append(f"{counts[names[0]]} of the {published} {topic} messages")
    if not short:
        return None
    return f"the bag has only {', '.join(short)} (the recorder fell behind)"


def salvage(bag: Path, say: Callable[[str], None]) -> Path | None:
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
