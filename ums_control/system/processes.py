"""The node processes of a run: their domain, environment, start, signals and exits.

Every process gets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a private
``ROS_DOMAIN_ID`` (:func:`choose_domain_id`, :func:`child_env`), runs in its own
process group and gets SIGTERM should the launcher die (``PR_SET_PDEATHSIG``): see
the docstring of :mod:`.launcher`, "Isolation".
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import random
import re
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from ..config import ConfigError
from . import nodes as node_table

DOMAIN_RANGE = (100, 232)
"""Range of the random private ROS_DOMAIN_ID."""

_PACKAGE_ROOT = Path(__file__).resolve().parents[2]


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


def _placed(cpus: tuple[int, ...], nice: int) -> Callable[[], None]:
    """:func:`_preexec`, then the CPU affinity ``cpus`` (empty: unchanged) and the niceness
    ``nice`` (0: unchanged; checked by :func:`.nodes.check_nice`), inherited by every
    thread the node creates."""

    def preexec() -> None:  # pragma: no cover - runs in the child
        _preexec()
        if cpus:
            os.sched_setaffinity(0, cpus)
        if nice:
            os.setpriority(os.PRIO_PROCESS, 0, nice)

    return preexec


def check_cpus(cpus: Sequence[int]) -> tuple[int, ...]:
    """``cpus`` as a CPU affinity this process may use.

    Raises
    ------
    ConfigError
        A CPU outside this process's own affinity (one line naming the ones it has).
    """
    allowed = sorted(os.sched_getaffinity(0))
    bad = [c for c in cpus if c not in allowed]
    if bad:
        raise ConfigError(f"--cpus: CPU {bad[0]} is not one of this machine's {allowed}")
    return tuple(int(c) for c in cpus)


def start_process(
    spec: node_table.NodeLaunch, work: Path, child: Mapping[str, str]
) -> NodeProcess:
    """Start the node ``spec`` (``python -m <module> --ros-args ...``), its output in
    ``work/<name>.log``; ``child`` is the environment of every node (:func:`child_env`)."""
    cmd = [sys.executable, "-m", spec.module, *spec.arguments, *spec.ros_args()]
    log_path = work / f"{spec.name}.log"
    log = log_path.open("wb")
    proc = subprocess.Popen(  # noqa: S603 - our own interpreter and modules
        cmd,
        stdin=subprocess.DEVNULL,
        stdout=log,
        stderr=subprocess.STDOUT,
        env=spec.environment(child),
        cwd=os.getcwd(),
        preexec_fn=_placed(spec.cpus, spec.nice),  # noqa: PLW1509 - no Python state used
    )
    return NodeProcess(spec.name, cmd, proc, log_path, log)


def describe_exit(code: int | None) -> str:
    """``exited with code 3``, ``was killed by SIGKILL``, ``is still running``."""
    if code is None:
        return "is still running"
    if code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        return f"was killed by {name}"
    return f"exited with code {code}"


def log_tail(path: Path, lines: int = 8) -> str:
    """The last ``lines`` lines of a node's log ("" when unreadable)."""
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


def signal_node(p: NodeProcess, sig: int) -> None:
    """Send ``sig`` to a node process that still runs."""
    if p.alive():
        with contextlib.suppress(ProcessLookupError):
            os.kill(p.pid, sig)


def wait_all(ps: Sequence[NodeProcess], timeout: float) -> None:
    """Wait up to ``timeout`` [s] in all for the processes ``ps`` to exit."""
    deadline = time.monotonic() + timeout
    for p in ps:
        remaining = max(0.0, deadline - time.monotonic())
        with contextlib.suppress(subprocess.TimeoutExpired):
            p.proc.wait(timeout=remaining)


def kill_stragglers(ps: Sequence[NodeProcess], say: Callable[[str], None]) -> None:
    """SIGKILL every process of ``ps`` still running, with a warning line each."""
    for p in ps:
        if p.alive():
            say(f"warning: node '{p.name}' (pid {p.pid}) did not stop: SIGKILL")
            p.killed = True
            signal_node(p, signal.SIGKILL)
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.proc.wait(timeout=5.0)
