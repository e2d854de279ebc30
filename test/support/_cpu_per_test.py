"""Opt-in pytest plugin: the CPU time of every test, its own and its child processes'.

With ``UMS_TEST_CPU=FILE`` set, test/conftest.py registers it and it writes one row per
test to FILE: ``[nodeid, own CPU s, children's CPU s, wall s]``. Children count once they
are reaped (the node processes a launcher starts, the CLI subprocesses, a Dask cluster's
workers when it closes). docs/notes/test-suite-cpu.md reads such a file; run it without
``-n`` so each process's counters are one test's.
"""

from __future__ import annotations

import json
import os
import resource
import time
from collections.abc import Iterator
from typing import Any

import pytest

_ROWS: list[tuple[str, float, float, float]] = []


def _cpu() -> tuple[float, float]:
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime, children.ru_utime + children.ru_stime


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item: pytest.Item, nextitem: Any) -> Iterator[None]:
    own, children = _cpu()
    wall = time.monotonic()
    yield
    own2, children2 = _cpu()
    _ROWS.append((item.nodeid, own2 - own, children2 - children, time.monotonic() - wall))


def pytest_sessionfinish(session: pytest.Session) -> None:
    path = os.environ["UMS_TEST_CPU"]
    with open(path, "w", encoding="utf-8") as f:
        json.dump(_ROWS, f)
