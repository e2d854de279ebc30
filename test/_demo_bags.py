"""Short lock-step demo bags from ``ums-control run`` (one per scenario and test process).

Made on first use with the command a user types, ``ums-control run SCENARIO --mode
lockstep --duration 1``, in a temporary directory removed at exit; later calls in the
same process return the same bag.
"""

from __future__ import annotations

import atexit
import functools
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
DURATION = 1.0


@functools.cache
def demo_bag(scenario: str) -> Path:
    """The bag of a 1 s lock-step run of ``scenario`` (asserts the run succeeded)."""
    root = Path(tempfile.mkdtemp(prefix="ums_demo_bag_"))
    atexit.register(shutil.rmtree, root, True)
    bag = root / scenario
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    cmd = [sys.executable, "-m", "ums_control.cli", "run", scenario, "--mode", "lockstep"]
    cmd += ["--duration", f"{DURATION:g}", "--bag", str(bag), "-q"]
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=240, check=False)
    assert p.returncode == 0, p.stdout + p.stderr
    assert (bag / "metadata.yaml").is_file(), p.stdout + p.stderr
    return bag
