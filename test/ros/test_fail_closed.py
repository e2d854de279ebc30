"""A node refuses a parameter file it does not fully understand (fail closed).

As a ros2_control controller refuses to configure: a key in the node's own section that
the node does not have (``k_1`` for ``k1``), a key in a ``/**`` section or a plain ``-p``
that no node of the model has, or a required gain that neither the files nor ``-p``
give, stops the node with one line naming the file, the section and the key, with the
closest known name. ``allow_defaults:=true`` runs on the schema defaults on purpose
(missing gains only; an unknown key is refused whatever it says). A managed node started
with ``autostart:=false`` fails its ``configure`` transition instead, and configures once
``param set`` gave the missing gain. A node process exits 2 with the line, no traceback.
"""

from __future__ import annotations

import copy
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml

rclpy = pytest.importorskip("rclpy")

from _inprocess import ros_context  # noqa: E402
from _procs import REPO, child_env, message_lines  # noqa: E402
from lifecycle_msgs.msg import State  # noqa: E402
from rclpy.lifecycle import TransitionCallbackReturn  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from ums_control.config import ConfigError, load_scenario  # noqa: E402
from ums_control.ros.controller_node import ControllerNode  # noqa: E402
from ums_control.ros.observer_node import ObserverNode  # noqa: E402
from ums_control.ros.plant_node import PlantNode  # noqa: E402
from ums_control.systems import system_for  # noqa: E402

pytestmark = pytest.mark.ros

SCENARIO = REPO / "config" / "fjm_pbsmo_pbhsmc.yaml"
NODES: dict[str, Callable[..., Any]] = {
    "plant": PlantNode,
    "observer": ObserverNode,
    "controller": ControllerNode,
}


def _raw() -> dict[str, Any]:
    return yaml.safe_load(SCENARIO.read_text(encoding="utf-8"))


def _write(tmp_path: Path, raw: dict[str, Any]) -> Path:
    path = tmp_path / "gains.yaml"
    path.write_text(yaml.safe_dump(raw), encoding="utf-8")
    return path


def _renamed(section: str, old: str, new: str) -> dict[str, Any]:
    raw = copy.deepcopy(_raw())
    params = raw[section]["ros__parameters"]
    params[new] = params.pop(old)
    return raw


def _without(section: str, key: str) -> dict[str, Any]:
    raw = copy.deepcopy(_raw())
    del raw[section]["ros__parameters"][key]
    return raw


@pytest.fixture()
def ctx(ros_domain_id: int) -> Iterator[Any]:
    with ros_context(ros_domain_id) as context:
        yield context


def _build(ctx: Any, role: str, path: Path, *extra: str) -> Any:
    args = ["--ros-args", "-r", "__ns:=/fc", "--params-file", str(path), *extra]
    return NODES[role](context=ctx, cli_args=args)


def _refusal(ctx: Any, role: str, path: Path, *extra: str) -> str:
    with pytest.raises(ConfigError) as exc:
        node = _build(ctx, role, path, *extra)
        node.destroy_node()
    msg = str(exc.value)
    assert "\n" not in msg
    return msg


MISSPELT = [
    ("controller", "/**/controller", "k1", "k_1"),
    ("controller", "/**/controller", "phi", "Phi"),
    ("observer", "/**/observer", "eta", "etta"),
    ("plant", "/**/plant", "duration", "durration"),
    ("controller", "/**", "K", "K_"),
]


@pytest.mark.parametrize("role,section,key,typo", MISSPELT, ids=[m[3] for m in MISSPELT])
def test_a_misspelt_key_stops_the_node(
    ctx: Any, tmp_path: Path, role: str, section: str, key: str, typo: str
) -> None:
    path = _write(tmp_path, _renamed(section, key, typo))
    msg = _refusal(ctx, role, path)
    assert msg.startswith(f"{path}: {section}: {typo} is not a parameter of ")
    assert msg.endswith(f"(did you mean {key}?)")


def test_a_misspelt_key_is_refused_with_allow_defaults(ctx: Any, tmp_path: Path) -> None:
    path = _write(tmp_path, _renamed("/**/controller", "k1", "k_1"))
    assert "k_1 is not a parameter" in _refusal(
        ctx, "controller", path, "-p", "allow_defaults:=true"
    )


def test_another_nodes_gain_in_the_own_section_is_refused(ctx: Any, tmp_path: Path) -> None:
    raw = _raw()
    raw["/**/observer"]["ros__parameters"]["k1"] = 1.15
    path = _write(tmp_path, raw)
    msg = _refusal(ctx, "observer", path)
    assert msg == f"{path}: /**/observer: k1 is a parameter of the controller, not of the observer"


def test_an_unknown_command_line_parameter_is_refused(ctx: Any) -> None:
    msg = _refusal(ctx, "controller", SCENARIO, "-p", "k_1:=2.0")
    assert "-p k_1: k_1 is not a parameter of any fjm node (did you mean k1?)" in msg
    msg = _refusal(ctx, "controller", SCENARIO, "-p", "controller:etta:=[1.0]")
    assert "-p controller:etta: etta is not a parameter of the controller" in msg


MISSING = [
    ("controller", "/**/controller", "k1"),
    ("controller", "/**/controller", "sigma"),
    ("controller", "/**", "J"),
    ("observer", "/**/observer", "mu"),
    ("observer", "/**", "rate"),
]


@pytest.mark.parametrize("role,section,key", MISSING, ids=[f"{m[0]}-{m[2]}" for m in MISSING])
def test_a_missing_gain_stops_the_node(
    ctx: Any, tmp_path: Path, role: str, section: str, key: str
) -> None:
    path = _write(tmp_path, _without(section, key))
    msg = _refusal(ctx, role, path)
    assert msg.startswith(f"/fc/{role}: {role}: missing required parameter {key} ")
    assert "docs/parameters.md" in msg


def test_a_missing_gain_given_by_the_command_line_is_enough(ctx: Any, tmp_path: Path) -> None:
    path = _write(tmp_path, _without("/**/controller", "k1"))
    node = _build(ctx, "controller", path, "-p", "k1:=2.5")
    try:
        assert node.config.scenario.controller.k1 == 2.5
    finally:
        node.destroy_node()


def test_allow_defaults_runs_on_the_defaults_on_purpose(ctx: Any, tmp_path: Path) -> None:
    path = _write(tmp_path, _without("/**/controller", "k1"))
    node = _build(ctx, "controller", path, "-p", "allow_defaults:=true")
    try:
        assert node.config.scenario.controller.k1 == 1.15  # the schema default
    finally:
        node.destroy_node()


PART = {"plant": "params", "observer": "observer", "controller": "controller"}
PLANT_PART = {"class1": "true_values"}
"""What a plant of another model is given instead of ``params``."""


def test_every_shipped_file_configures_every_node(ctx: Any) -> None:
    """The shipped files give every required key: no node refuses one, and each runs on
    the file's own gains."""
    for path in sorted((REPO / "config").glob("*.yaml")):
        sf = load_scenario(path)
        if not system_for(sf.model).runs_on_nodes:
            continue
        for role in sf.sections:
            node = _build(ctx, role, path)
            part = PLANT_PART.get(sf.model, "params") if role == "plant" else PART[role]
            try:
                used = getattr(node.config.scenario, part)
                assert used == getattr(sf.scenario, part), (path.name, role)
            finally:
                node.destroy_node()


def test_a_managed_node_fails_configure_then_configures_once_given(
    ctx: Any, tmp_path: Path
) -> None:
    path = _write(tmp_path, _without("/**/controller", "k1"))
    node = _build(ctx, "controller", path, "-p", "autostart:=false")
    try:
        assert node.trigger_configure() == TransitionCallbackReturn.FAILURE
        assert "missing required parameter k1" in node.configure_error
        assert node._state_machine.current_state[0] == State.PRIMARY_STATE_UNCONFIGURED
        node.set_parameters([Parameter("k1", value=3.0)])
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        assert node.config.scenario.controller.k1 == 3.0
    finally:
        node.destroy_node()


def test_a_node_process_exits_2_with_one_line(tmp_path: Path) -> None:
    path = _write(tmp_path, _renamed("/**/controller", "k1", "k_1"))
    cmd = [sys.executable, "-m", "ums_control.ros.controller_node", "--ros-args"]
    proc = subprocess.run(
        [*cmd, "--params-file", str(path)],
        cwd=REPO,
        env=child_env(tmp_path),
        capture_output=True,
        text=True,
        timeout=120,
    )
    lines = message_lines(proc.stderr)
    assert proc.returncode == 2, proc.stderr
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert f"{path}: /**/controller: k_1 is not a parameter of the controller" in lines[0]
    assert lines[0].endswith("(did you mean k1?)")


def test_the_lemma_3_warning_comes_once_per_node(
    ctx: Any, capfd: pytest.CaptureFixture[str]
) -> None:
    """The paper's observer gains violate Lemma 3: one warning with the pointer to why,
    not one more at every ``param set`` or configure."""
    node = _build(ctx, "observer", SCENARIO)
    try:
        node.set_parameters([Parameter("eta", value=[0.56, 0.21, 0.44, 0.65])])
        node.set_parameters([Parameter("eta", value=[0.55, 0.21, 0.44, 0.65])])
        assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
        assert node.trigger_cleanup() == TransitionCallbackReturn.SUCCESS
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
    finally:
        node.destroy_node()
    err = capfd.readouterr().err
    lines = [ln for ln in err.splitlines() if "Lemma 3" in ln]
    assert len(lines) == 1, err
    assert "docs/reproduction.md, deviation 6" in lines[0]


def test_an_unquoted_n_for_a_string_is_refused_as_rcl_reads_it(ctx: Any, tmp_path: Path) -> None:
    """``effort_unit: N`` (newton) is the boolean false to ROS 2's parameter-file parser: the
    node says so and how to fix it, and the offline loader refuses the same file alike
    (before, the offline run took the string while the node failed on a type error)."""
    from ums_control.config import load_scenario

    text = (REPO / "config" / "twomass_pbsmo_pbhsmc.yaml").read_text(encoding="utf-8")
    bad = tmp_path / "twomass_unquoted.yaml"
    bad.write_text(text.replace('effort_unit: "N"', "effort_unit: N"), encoding="utf-8")
    assert bad.read_text(encoding="utf-8") != text
    msg = _refusal(ctx, "plant", bad)
    assert "system.effort_unit: expected a string, got the boolean false" in msg
    assert "quote it" in msg
    with pytest.raises(ConfigError, match=r"system\.effort_unit: expected a string, got the "):
        load_scenario(bad)
    assert load_scenario(REPO / "config" / "twomass_pbsmo_pbhsmc.yaml").scenario is not None
