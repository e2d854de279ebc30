"""Each node declares exactly its rows of the parameter table, with the rows' descriptors.

Nodes built in process for every model and role, and the recorder: the names they
declare (besides rclpy's own) are the table's rows for them
(:func:`ums_control.params.specs_for` + :func:`~ums_control.params.node_specs`,
:func:`~ums_control.params.recorder_specs`), and ``ros2 param describe`` shows each
row's description and read-only flag.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from _inprocess import ros_context
from _repo import REPO

rclpy = pytest.importorskip("rclpy")

from rclpy.parameter import Parameter  # noqa: E402

from ums_control.params import ParamSpec, node_specs, recorder_specs, specs_for  # noqa: E402
from ums_control.ros.controller_node import ControllerNode  # noqa: E402
from ums_control.ros.observer_node import ObserverNode  # noqa: E402
from ums_control.ros.plant_node import PlantNode  # noqa: E402
from ums_control.ros.recorder_node import RecorderNode  # noqa: E402

pytestmark = pytest.mark.ros

RCLPY_OWN = {"use_sim_time", "start_type_description_service"}
"""Parameters rclpy declares on every node."""
NODES = {"plant": PlantNode, "observer": ObserverNode, "controller": ControllerNode}
CASES = [
    ("fjm_pbsmo_pbhsmc", "fjm", "plant"),
    ("fjm_pbsmo_pbhsmc", "fjm", "observer"),
    ("fjm_pbsmo_pbhsmc", "fjm", "controller"),
    ("usv_pbhsmc", "usv", "plant"),
    ("usv_pbhsmc", "usv", "controller"),
    ("fjm_class1", "class1", "plant"),
    ("fjm_class1", "class1", "observer"),
    ("fjm_class1", "class1", "controller"),
]


@pytest.fixture()
def ctx(ros_domain_id: int) -> Iterator[Any]:
    with ros_context(ros_domain_id) as context:
        yield context


def assert_declares_rows(node: Any, rows: dict[str, ParamSpec]) -> None:
    declared = set(node._parameters) - RCLPY_OWN
    assert declared == set(rows), (
        f"not rows: {sorted(declared - set(rows))}, rows not declared: "
        f"{sorted(set(rows) - declared)}"
    )
    for name, spec in rows.items():
        d = node.describe_parameter(name)
        assert (d.description, d.read_only) == (spec.description, spec.read_only), name


@pytest.mark.parametrize(("scenario", "model", "role"), CASES)
def test_loop_node_declares_its_rows(ctx: Any, scenario: str, model: str, role: str) -> None:
    args = ["--ros-args", "--params-file", str(REPO / "config" / f"{scenario}.yaml")]
    node = NODES[role](context=ctx, cli_args=args, use_global_arguments=False)
    try:
        assert node.model == model
        assert_declares_rows(node, {**specs_for(model, role), **node_specs(model, role)})
    finally:
        node.destroy_node()


def test_recorder_declares_its_rows(ctx: Any, tmp_path: Path) -> None:
    scenario = str(REPO / "config" / "fjm_pbsmo_pbhsmc.yaml")
    node = RecorderNode(
        context=ctx,
        use_global_arguments=False,
        parameter_overrides=[
            Parameter("parameters_file", value=scenario),
            Parameter("bag", value=str(tmp_path / "bag")),
        ],
    )
    try:
        assert_declares_rows(node, recorder_specs())
        assert node.get_parameter("bag").value == str(tmp_path / "bag")
    finally:
        node._close_bag()
        node.destroy_node()


def test_recorder_refuses_a_value_off_its_row(ctx: Any, tmp_path: Path) -> None:
    """The row's bound is the recorder's check: one line naming the parameter."""
    from ums_control.config import ConfigError

    with pytest.raises(ConfigError, match=r"^recorder: take_period: must be > 0, got 0$"):
        RecorderNode(
            context=ctx,
            use_global_arguments=False,
            parameter_overrides=[
                Parameter("parameters_file", value=str(REPO / "config" / "usv_pbhsmc.yaml")),
                Parameter("bag", value=str(tmp_path / "bag")),
                Parameter("take_period", value=0.0),
            ],
        )
    assert not (tmp_path / "bag").exists()
