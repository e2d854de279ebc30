"""``ums-control run --compose``: plant, observer and controller in one process, the same bag.

The bag of a composed run equals the offline simulator bit for bit (the same check as
``test_fjm_bag_equals_offline_simulation`` on the separate processes), and the node
table starts two processes: the recorder and one composed loop process.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from ums_control.config import load_scenario
from ums_control.core.simulate import simulate
from ums_control.system import nodes as system


def test_the_composed_node_table_is_recorder_and_one_loop_process(tmp_path: Path) -> None:
    plan = system.prepare_run("fjm_pbsmo_pbhsmc", tmp_path, mode="lockstep", compose=True)
    assert [n.name for n in plan.nodes] == ["recorder", "plant"]
    loop = plan.nodes[1]
    assert loop.module == system.COMPOSE_MODULE
    assert loop.hosts == ("plant", "observer", "controller")
    args = loop.ros_args()
    assert "__node:=plant" not in " ".join(args)  # each node keeps its own name
    assert args[-2:] == ["--params-file", str(plan.params_file)]
    (tmp_path / "x").mkdir()
    separate = system.prepare_run("fjm_pbsmo_pbhsmc", tmp_path / "x", mode="lockstep")
    assert separate.parameters == plan.parameters  # the same parameter file
    assert [n.name for n in separate.nodes] == ["recorder", "controller", "observer", "plant"]


@pytest.mark.ros
@pytest.mark.parametrize(
    ("scenario", "compose", "profiled"),
    [
        ("fjm_pbsmo_pbhsmc", True, False),
        ("usv_pbhsmc", True, False),
        ("fjm_pbsmo_pbhsmc", True, True),
        ("fjm_pbsmo_pbhsmc", False, True),
    ],
)
def test_a_run_records_the_offline_simulation_composed_or_profiled(
    tmp_path: Path, ros_domain_id: int, scenario: str, compose: bool, profiled: bool
) -> None:
    """Composed (``run --compose``) or under the loop profile (``$UMS_LOOP_PROFILE``, the
    benchmark's breakdown runs), the bag equals the offline simulator bit for bit."""
    from ums_control.bag.signals import signals_from_bag
    from ums_control.ros.loop_profile import ENV, read_profiles
    from ums_control.system.launcher import run_system

    duration = 1.0
    bag = tmp_path / "bag"
    env = dict(os.environ)
    if profiled:
        env[ENV] = str(tmp_path / "profile")
    res = run_system(
        scenario,
        mode="lockstep",
        duration=duration,
        bag=bag,
        domain_id=ros_domain_id,
        progress=False,
        verbose=False,
        compose=compose,
        work_parent=tmp_path,
        env=env,
    )
    assert res.exit_code == 0, res.message
    loop = {"plant"} if compose else {"plant", "observer", "controller"}
    assert set(res.exit_codes) == {"recorder", *loop}
    got = signals_from_bag(bag)
    off = simulate(load_scenario(scenario).scenario, duration=duration)
    assert got.meta["missing"] == {} and got.meta["incomplete"] == []
    for k, v in off.signals.items():
        np.testing.assert_array_equal(got.signals[k], v, err_msg=k)  # bit for bit
    profiles = read_profiles(tmp_path / "profile")
    if not profiled:
        assert profiles == []
        return
    hosted = sorted(sorted(p["nodes"]) for p in profiles)
    want = (
        [["controller", "observer", "plant"]]
        if compose
        else [["controller"], ["observer"], ["plant"]]
    )
    assert hosted == want
    steps = int(round(duration / float(off.meta["dt"])))
    calls = {k: v[0] for p in profiles for k, v in p["callbacks"].items()}
    assert calls["plant effort_controller/commands"] >= steps + 1  # one per sample 0..N
    assert calls["observer joint_states"] == steps + 1
    assert calls["controller joint_states/estimate"] == steps + 1
