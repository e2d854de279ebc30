"""The child processes of the ROS benchmarks: their domains, environment, end, result.

Each measurement runs in a ``ROS_DOMAIN_ID`` of its own in :data:`DOMAIN_RANGE`
(:func:`_domains`), with the launcher's child environment (localhost discovery,
:func:`_env`); its processes are killed afterwards (:func:`_kill`), and a bare
script's result is the last JSON line it printed (:func:`_last_json`).
"""

from __future__ import annotations

import contextlib
import json
import random
import subprocess
from typing import Any

DOMAIN_RANGE = (150, 199)


def _domains(n: int) -> list[int]:
    """``n`` distinct ROS_DOMAIN_IDs in :data:`DOMAIN_RANGE` that look unused."""
    from ..system.launcher import domain_in_use

    ids = list(range(DOMAIN_RANGE[0], DOMAIN_RANGE[1] + 1))
    random.shuffle(ids)
    free = [d for d in ids if not domain_in_use(d)]
    out = (free + [d for d in ids if d not in free])[:n]
    return out


def _env(domain_id: int) -> dict[str, str]:
    from ..system.launcher import child_env

    return child_env(domain_id)


def _kill(procs: list[subprocess.Popen[Any]]) -> None:
    for p in procs:
        if p.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                p.kill()
    for p in procs:
        with contextlib.suppress(subprocess.TimeoutExpired):
            p.wait(timeout=5.0)


def _last_json(text: str) -> dict[str, Any]:
    for line in reversed(text.strip().splitlines()):
        line = line.strip()
        if line.startswith("{"):
            return dict(json.loads(line))
    raise RuntimeError(f"no result from the child process: {text[-300:]!r}")
