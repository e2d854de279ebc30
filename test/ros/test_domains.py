"""The ROS domains of the test processes: what one xdist worker uses, no other may.

A fresh-clone CI run failed three of test_launcher's bag checks with 2302 messages
per topic against 2001: another worker's child (the 0.3 s demo, 301 samples) had
drawn its fresh domain from 100..231 whatever the worker, landed on the first
worker's own domain, and the recorder there recorded both systems. These tests hold
the allocator of ``test/support/_procs.py`` (used by conftest.py for each process's own
domain and by the tests for every child and extra ROS context) to disjoint lanes.
"""

from __future__ import annotations

import os

from _procs import (
    DOMAIN_LANES,
    DOMAIN_SLOTS,
    child_domain,
    domain_id,
    lane_domain,
    own_domain,
)

PIDS = range(1, 40_000, 37)


def _worker_domains(worker: int, pid: int, children: int = 60) -> set[int]:
    return {own_domain(worker, pid)} | {child_domain(worker, pid, n) for n in range(children)}


def test_two_workers_never_share_a_domain() -> None:
    gw0 = set().union(*(_worker_domains(0, pid) for pid in PIDS))
    gw1 = set().union(*(_worker_domains(1, pid) for pid in PIDS))
    assert gw0 and gw1 and not gw0 & gw1


def test_every_worker_lane_is_disjoint_and_in_range() -> None:
    lanes = [{lane_domain(w, s) for s in range(DOMAIN_SLOTS)} for w in range(DOMAIN_LANES)]
    everything = set().union(*lanes)
    assert sum(map(len, lanes)) == len(everything) == DOMAIN_LANES * DOMAIN_SLOTS
    assert min(everything) == 1 and max(everything) == 232  # 0 (the default) is left alone


def test_a_child_never_gets_its_parents_domain_and_the_next_28_differ() -> None:
    for pid in PIDS:
        own = own_domain(1, pid)
        kids = [child_domain(1, pid, n) for n in range(DOMAIN_SLOTS - 1)]
        assert own not in kids
        assert len(set(kids)) == DOMAIN_SLOTS - 1, (pid, kids)


def test_this_process_follows_the_allocator() -> None:
    assert int(os.environ["ROS_DOMAIN_ID"]) == own_domain()
    fresh = domain_id()
    assert fresh != own_domain() and (fresh - 1) % DOMAIN_LANES == (own_domain() - 1) % 8
    # The lane follows the xdist worker's name (gw0, gw1, ...), not only the formula.
    name = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
    assert (int(os.environ["ROS_DOMAIN_ID"]) - 1) % DOMAIN_LANES == int(name[2:]) % DOMAIN_LANES
