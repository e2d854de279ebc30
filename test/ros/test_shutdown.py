"""A stop by SIGINT or SIGTERM, once or twice, at any moment, is quiet (issue 10 item 2).

Every node process (plant, observer, controller, recorder) is signalled at a seeded
random moment: during its start-up (imports, ``rclpy.init``, node construction),
while it runs, and — with a second signal 5 ms or a random few hundred ms after the
first — during its teardown. It must exit with 0 and print no traceback, no
``[FATAL]``/``[ERROR]``, no "Failed to publish", no ``KeyboardInterrupt``.

The moment is drawn after the process has its stop handlers (SIGTERM shows as
caught in ``/proc/<pid>/status``): what comes before is the interpreter's own start,
before any of our code runs (see :mod:`ums_control.ros.stop`).

A whole lock-step system (the launcher's node table: recorder, controller,
observer, plant) is stopped the way ``ros2 launch`` stops it — every process
signalled twice, 5 ms apart — while messages flow; the controller's last command
is its zero command.
"""

from __future__ import annotations

import random
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")

from _procs import REPO, child_env  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from ums_control import interface as itf  # noqa: E402
from ums_control.system import nodes as system  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]

CONFIG = REPO / "config"
SCENARIO = CONFIG / "fjm_pbsmo_pbhsmc.yaml"
NODES = ("plant", "observer", "controller", "recorder")
BAD = ("Traceback", "[FATAL]", "[ERROR]", "Failed to publish", "KeyboardInterrupt", "Exception")
SEED = 20240610
HANDLERS_TIMEOUT = 60.0
EXIT_TIMEOUT = 60.0
VENV_BIN = Path(sys.executable).parent


def node_cmd(role: str, ros_args: Sequence[str]) -> list[str]:
    """The console script ``ums-<role>-node`` (what ``ros2 run`` ends up running)."""
    script = VENV_BIN / f"ums-{role}-node"
    if script.exists():
        return [str(script), "--ros-args", *ros_args]
    return [sys.executable, "-m", f"ums_control.ros.{role}_node", "--ros-args", *ros_args]


def role_args(role: str, tmp: Path) -> list[str]:
    if role == "recorder":
        return ["-p", f"parameters_file:={SCENARIO}", "-p", f"bag:={tmp / 'bag'}"]
    return ["--params-file", str(SCENARIO)]


def catches_sigterm(pid: int) -> bool:
    """SIGTERM is caught (our stop handler is installed) per ``/proc/<pid>/status``."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    for line in text.splitlines():
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) & (1 << (signal.SIGTERM - 1)))
    return False


def wait_for_handlers(p: subprocess.Popen[str]) -> None:
    end = time.monotonic() + HANDLERS_TIMEOUT
    while not catches_sigterm(p.pid):
        assert p.poll() is None, f"exited before its handlers were installed: {p.args}"
        assert time.monotonic() < end, "stop handlers never installed"
        time.sleep(0.002)


def assert_quiet(name: str, p: subprocess.Popen[str], what: str) -> None:
    try:
        out, err = p.communicate(timeout=EXIT_TIMEOUT)
    except subprocess.TimeoutExpired:
        p.kill()
        out, err = p.communicate()
        raise AssertionError(f"{name} ({what}): did not exit\n{err[-3000:]}") from None
    assert p.returncode == 0, f"{name} ({what}): exit {p.returncode}\n{err[-3000:]}"
    for bad in BAD:
        assert bad not in err and bad not in out, f"{name} ({what}): {bad!r} in\n{err[-3000:]}"


# (name, signals, delay after the handlers [s] range, gap between the signals [s] range)
CASES = [
    ("sigint-twice-startup", (signal.SIGINT, signal.SIGINT), (0.0, 0.8), (0.005, 0.005)),
    ("sigint-twice-running", (signal.SIGINT, signal.SIGINT), (0.8, 3.0), (0.005, 0.005)),
    ("sigterm-twice", (signal.SIGTERM, signal.SIGTERM), (0.0, 3.0), (0.005, 0.005)),
    ("sigint-then-teardown", (signal.SIGINT, signal.SIGINT), (0.0, 3.0), (0.02, 0.4)),
    ("sigint-then-sigterm", (signal.SIGINT, signal.SIGTERM), (0.0, 3.0), (0.005, 0.4)),
    ("sigterm-once", (signal.SIGTERM,), (0.0, 3.0), (0.0, 0.0)),
]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_every_node_stops_quietly(case: tuple, tmp_path: Path) -> None:
    """Each node process, signalled at a seeded random moment, exits 0 without noise."""
    name, sigs, delay_range, gap_range = case
    rng = random.Random(f"{SEED}-{name}")
    env = child_env(tmp_path)
    env.pop("PYTHONPATH", None)  # the console scripts import the installed package
    procs: dict[str, subprocess.Popen[str]] = {}
    plan: dict[str, tuple[float, float]] = {}
    try:
        for role in NODES:
            # own namespace each: the nodes stay apart (no loop), each in its own start-up
            args = ["-r", f"__ns:=/{role}_{name.replace('-', '_')}", *role_args(role, tmp_path)]
            procs[role] = subprocess.Popen(
                node_cmd(role, args),
                cwd=tmp_path,
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
            )
            plan[role] = (rng.uniform(*delay_range), rng.uniform(*gap_range))
        errors: list[BaseException] = []

        def signal_later(p: subprocess.Popen[str], delay: float, gap: float) -> None:
            try:
                wait_for_handlers(p)
                time.sleep(delay)
                for i, sig in enumerate(sigs):
                    if i:
                        time.sleep(gap)
                    if p.poll() is None:
                        p.send_signal(sig)
            except BaseException as exc:  # reported by the test thread
                errors.append(exc)

        threads = [
            threading.Thread(target=signal_later, args=(p, *plan[role]))
            for role, p in procs.items()
        ]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        if errors:
            raise errors[0]
        for role, p in procs.items():
            delay, gap = plan[role]
            assert_quiet(role, p, f"{name}: delay {delay:.3f} s, gap {gap:.3f} s")
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()


def test_running_system_stops_quietly_like_ros2_launch(tmp_path: Path) -> None:
    """Lock-step system, messages flowing: SIGINT twice to every node at once."""
    rng = random.Random(f"{SEED}-system")
    ns = "/quiet"
    plan = system.prepare_run(
        SCENARIO, tmp_path, mode="lockstep", duration=60.0, namespace=ns, bag=tmp_path / "bag"
    )
    env = child_env(tmp_path)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("quiet_probe", context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    commands: list[float] = []
    qos = QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=100000
    )
    node.create_subscription(
        Float64MultiArray,
        f"{ns}/{itf.TOPIC_EFFORT_COMMANDS}",
        lambda m: commands.append(itf.decode_effort_command(m)),
        qos,
    )
    procs: dict[str, subprocess.Popen[str]] = {}
    try:
        for n in plan.nodes:
            procs[n.name] = subprocess.Popen(
                [sys.executable, "-m", n.module, *n.ros_args()],
                cwd=REPO,
                env=n.environment(env),
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
            )
        end = time.monotonic() + 120.0
        while len(commands) < 200:  # the loop runs
            assert all(p.poll() is None for p in procs.values()), "a node exited"
            assert time.monotonic() < end, "the loop did not start"
            executor.spin_once(timeout_sec=0.05)
        t_stop = time.monotonic() + rng.uniform(0.0, 1.0)
        while time.monotonic() < t_stop:
            executor.spin_once(timeout_sec=0.01)
        for sig_round in range(2):
            for p in procs.values():
                p.send_signal(signal.SIGINT)
            if not sig_round:
                time.sleep(0.005)
        deadline = time.monotonic() + EXIT_TIMEOUT
        while any(p.poll() is None for p in procs.values()) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        for _ in range(20):  # whatever was still in flight
            executor.spin_once(timeout_sec=0.01)
        for name, p in procs.items():
            assert_quiet(name, p, "system, SIGINT twice")
        assert commands[-1] == 0.0, commands[-5:]
        assert any(u != 0.0 for u in commands)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        ctx.try_shutdown()


def test_stop_handlers_only_in_node_processes() -> None:
    """Importing the package elsewhere (this test process) leaves the handlers alone."""
    from ums_control.ros import stop

    assert not stop.is_node_process()
    assert not stop.handlers_installed()
    assert signal.getsignal(signal.SIGTERM) is not stop._on_signal
