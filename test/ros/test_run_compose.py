"""``ums-control run --compose``: plant, observer and controller in one process, the same bag.

The bag of a composed run equals the offline simulator bit for bit (the same check as
``test_fjm_bag_equals_offline_simulation`` on the separate processes), and the node
table starts two processes: the recorder and one composed loop process.
"""

from __future__ import annotations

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
@pytest.mark.parametrize("scenario", ["fjm_pbsmo_pbhsmc", "usv_pbhsmc"])
def test_a_composed_run_records_the_offline_simulation(
    tmp_path: Path, ros_domain_id: int, scenario: str
) -> None:
    from ums_control.bag.signals import signals_from_bag
    from ums_control.system.launcher import run_system

    duration = 1.0
    bag = tmp_path / "bag"
    res = run_system(
        scenario,
        mode="lockstep",
        duration=duration,
        bag=bag,
        domain_id=ros_domain_id,
        progress=False,
        verbose=False,
        compose=True,
        work_parent=tmp_path,
    )
    assert res.exit_code == 0, res.message
    assert set(res.exit_codes) == {"recorder", "plant"}
    got = signals_from_bag(bag)
    off = simulate(load_scenario(scenario).scenario, duration=duration)
    assert got.meta["missing"] == {} and got.meta["incomplete"] == []
    for k, v in off.signals.items():
        np.testing.assert_array_equal(got.signals[k], v, err_msg=k)  # bit for bit
