"""Short lock-step demo bags from ``ums-control run`` (one per scenario and test session).

Made on first use with the command a user types, ``ums-control run SCENARIO --mode
lockstep --duration 1`` (2 for ``fjm_pbsmo_pbhsmc``: :data:`LONGER`), in the session's
shared directory (:func:`shared_dir`, set up by ``test/conftest.py`` in the controller and
inherited by every xdist worker, removed at exit): the first worker that needs a
scenario's bag makes it under a file lock, the others wait for it and read the same bag
(before, each worker made its own: 3 bags of ~10 s each twice per ``pytest -n 2``). Later
calls in the same process return the same path without touching the lock.
"""

from __future__ import annotations

import atexit
import fcntl
import functools
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from _repo import REPO

DURATION = 1.0
"""Length of a demo bag [s], unless :data:`LONGER` names its scenario."""

LONGER: dict[str, float] = {"fjm_pbsmo_pbhsmc": 2.0}
"""Scenarios whose demo bag is longer [s]: test_replay.py replays the FJM bag and needs its
2,001 samples (a reader stalled through a 4x replay; a writer history of 1,000 must lose
samples). Before, it made a 2 s bag of its own beside the 1 s one (a run start-up more)."""

SHARED_ENV = "UMS_TEST_SHARED"
"""Environment variable naming the session's shared directory (test/conftest.py)."""


def make_shared_dir() -> None:
    """Create the session's shared directory unless an ancestor process did (conftest)."""
    if os.environ.get(SHARED_ENV):
        return  # an xdist worker: the controller's directory
    root = tempfile.mkdtemp(prefix="ums_test_shared_")
    os.environ[SHARED_ENV] = root
    atexit.register(shutil.rmtree, root, True)


def shared_dir() -> Path:
    """The directory every process of this test session shares."""
    make_shared_dir()
    return Path(os.environ[SHARED_ENV])


@contextmanager
def locked(path: Path) -> Iterator[None]:
    """Hold an exclusive ``flock`` on ``path`` (other workers block until released)."""
    with path.open("a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def duration(scenario: str) -> float:
    """The length of ``scenario``'s demo bag [s]."""
    return LONGER.get(scenario, DURATION)


@functools.cache
def demo_bag(scenario: str) -> Path:
    """The bag of a :func:`duration` lock-step run of ``scenario`` (asserts it succeeded)."""
    root = shared_dir() / "demo_bags"
    root.mkdir(exist_ok=True)
    bag = root / scenario
    with locked(root / f"{scenario}.lock"):
        if (bag / "metadata.yaml").is_file():
            return bag  # another worker made it
        shutil.rmtree(bag, ignore_errors=True)  # a failed earlier attempt
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
        cmd = [sys.executable, "-m", "ums_control.cli", "run", scenario, "--mode", "lockstep"]
        cmd += ["--duration", f"{duration(scenario):g}", "--bag", str(bag), "-q"]
        p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=240, check=False)
        assert p.returncode == 0, p.stdout + p.stderr
        assert (bag / "metadata.yaml").is_file(), p.stdout + p.stderr
    return bag
