"""Parameter files and command-line parameters of the node processes (docs/design.md §6).

* Every shipped scenario file applies to nodes in any namespace: each node of its
  model, started as a process under a two-level namespace with the file, declares
  exactly the values ``load_scenario`` reads from its section (``type``, gains,
  model parameters, ...), read back through the node's ``get_parameters`` service.
* A node none of whose ``--params-file`` sections applies (a plain ``observer:`` key
  under a namespace, or no file at all) refuses to start: exit 2, one line naming
  the file and the section it needs, no traceback; ``-p allow_defaults:=true``
  starts it on the defaults on purpose.
"""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import pytest
import yaml

rclpy = pytest.importorskip("rclpy")

from _procs import REPO, child_env, message_lines, run_many, stop_processes  # noqa: E402
from rcl_interfaces.srv import GetParameters  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import parameter_value_to_python  # noqa: E402

from ums_control.config import load_scenario  # noqa: E402
from ums_control.systems import system_for  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]

CONFIG = REPO / "config"
FILES = sorted(
    p
    for p in CONFIG.glob("*.yaml")
    if system_for(
        yaml.safe_load(p.read_text(encoding="utf-8"))["/**"]["ros__parameters"]["model"]
    ).runs_on_nodes
)
"""The shipped files the nodes run (every registered system's, class1's included)."""
START_TIMEOUT = 120.0


def roles(model: str) -> tuple[str, ...]:
    return ("plant", "controller") if model == "usv" else ("plant", "observer", "controller")


def node_cmd(role: str, *ros_args: str) -> list[str]:
    return [sys.executable, "-m", f"ums_control.ros.{role}_node", "--ros-args", *ros_args]


class Probe:
    """A test node on the children's domain that reads their parameters."""

    def __init__(self, domain_id: int) -> None:
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.node = rclpy.create_node("param_probe", context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)

    def get(self, fqn: str, names: Sequence[str], procs: Sequence[subprocess.Popen[str]]) -> dict:
        """``names`` of node ``fqn`` (waits for its service while the processes live)."""
        client = self.node.create_client(GetParameters, f"{fqn}/get_parameters")
        end = time.monotonic() + START_TIMEOUT
        while not client.service_is_ready():
            dead = [p for p in procs if p.poll() is not None]
            assert not dead, f"{fqn}: a node exited: {[p.args for p in dead]}"
            assert time.monotonic() < end, f"{fqn}: no parameter service"
            self.executor.spin_once(timeout_sec=0.05)
        # A request sent the moment the service is ready can lose its answer (the
        # server's reply writer may not have matched this client's reader yet):
        # ask again every few seconds.
        request = GetParameters.Request(names=list(names))
        fut = client.call_async(request)
        asked = time.monotonic()
        end = asked + START_TIMEOUT
        while not fut.done():
            assert time.monotonic() < end, f"{fqn}: get_parameters unanswered"
            if time.monotonic() - asked > 5.0:
                fut, asked = client.call_async(request), time.monotonic()
            self.executor.spin_once(timeout_sec=0.05)
        values = [parameter_value_to_python(v) for v in fut.result().values]
        self.node.destroy_client(client)
        return dict(zip(names, values, strict=True))

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.ctx.try_shutdown()


@pytest.fixture()
def children(tmp_path: Path) -> Iterator[tuple[dict[str, str], Probe, list[Any]]]:
    """(environment of the children, a probe on their domain, list to append them to)."""
    env = child_env(tmp_path)
    probe = Probe(int(env["ROS_DOMAIN_ID"]))
    procs: list[subprocess.Popen[str]] = []
    try:
        yield env, probe, procs
    finally:
        stop_processes(procs)
        probe.close()


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, (list, tuple)) else value


def test_namespaced_nodes_run_the_scheme_their_file_names(ros_domain_id: int) -> None:
    """Each node of each shipped file, namespaced, declares the file's values.

    In process: each node is built with the arguments its process gets
    (``--ros-args -r __ns:=... --params-file FILE``, which rcl parses the same way in a
    node's ``cli_args``) and its parameters are read as its ``get_parameters`` service
    answers them (``parameter_value_to_python``). Before, this started 2-3 processes per
    file and asked each over DDS (~30 s); that a node *process* takes ``__ns`` and
    ``--params-file`` from its command line is shown by
    :func:`test_command_line_parameters_win_over_the_file` and
    :func:`test_allow_defaults_starts_on_the_defaults`.
    """
    from ums_control.ros.controller_node import ControllerNode
    from ums_control.ros.observer_node import ObserverNode
    from ums_control.ros.plant_node import PlantNode

    classes = {"plant": PlantNode, "observer": ObserverNode, "controller": ControllerNode}
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    kinds = set()
    try:
        for i, path in enumerate(FILES):
            sf = load_scenario(path)
            for role in roles(sf.model):
                ns = f"/f{i}/{role[0]}"
                args = ["--ros-args", "-r", f"__ns:={ns}", "--params-file", str(path)]
                node = classes[role](context=ctx, cli_args=args)
                try:
                    fqn = node.get_fully_qualified_name()
                    assert fqn == f"{ns}/{role}", (path.name, fqn)
                    values = dict(sf.sections[role])
                    got = {
                        p.name: parameter_value_to_python(p.get_parameter_value())
                        for p in node.get_parameters(list(values))
                    }
                    assert {k: _plain(v) for k, v in got.items()} == values, (path.name, fqn)
                    kinds.add(values.get("type"))
                finally:
                    node.destroy_node()
    finally:
        ctx.try_shutdown()
    assert {"smo", "pbsmo", "hsmc", "pbhsmc"} <= kinds  # not only the defaults


# The scenario fields each node owns (the rest of a node's scenario is defaults).
OWNED: dict[str, tuple[str, ...]] = {
    "plant": ("params", "initial_state", "run", "path", "engine"),
    "observer": ("params", "observer", "initial_estimate"),
    "controller": ("params", "controller"),
}


def _owned(scn: Any, role: str) -> dict[str, Any]:
    fields = [f for f in OWNED[role] if hasattr(scn, f)]
    return {f: getattr(scn, f) for f in fields if not (role != "plant" and f == "run")}


def _model(obj: Any) -> Any:
    """The model parameters an object computes with: the FJM's or USV's ``params``, a
    class-(1) system's constant values (its expressions are read-only)."""
    return obj.params if hasattr(obj, "params") else tuple(obj.model.values)


def _in_use(node: Any, role: str) -> dict[str, Any]:
    """The core objects node ``role`` computes with (not its parameters)."""
    if role == "controller":
        scn = node._scenario  # what _on_estimate / _on_odom pass to the control law
        return {"params": _model(scn), "controller": scn.controller}
    if role == "observer":
        obs = node.observer
        return {"params": _model(obs), "observer": obs.gains, "x0": obs.estimate}
    return {"params": _model(node.plant), "state": tuple(node.plant.state), "steps": node.steps}


def _expected_in_use(scn: Any, role: str) -> dict[str, Any]:
    if role == "controller":
        return {"params": _model(scn), "controller": scn.controller}
    if role == "observer":
        return {"params": _model(scn), "observer": scn.observer, "x0": scn.initial_estimate}
    plant = scn.params if hasattr(scn, "params") else tuple(scn.true_values)
    return {"params": plant, "state": scn.initial_state, "steps": scn.run.steps}


def test_namespaced_nodes_compute_with_their_files_values(ros_domain_id: int) -> None:
    """Every shipped file, every node of its model, namespaced: the gains in use are the file's.

    In-process, so the comparison is on the node's built dataclasses and on the core
    objects it runs (a node that declares ``k1`` from the file but builds its
    controller without it fails here, not only on ``get_parameters``).
    """
    from ums_control.ros.controller_node import ControllerNode
    from ums_control.ros.observer_node import ObserverNode
    from ums_control.ros.plant_node import PlantNode

    classes = {"plant": PlantNode, "observer": ObserverNode, "controller": ControllerNode}
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    checked: set[tuple[str, str]] = set()
    try:
        for i, path in enumerate(FILES):
            sf = load_scenario(path)
            for role in roles(sf.model):
                node = classes[role](
                    context=ctx,
                    namespace=f"/fleet/f{i}",
                    cli_args=["--ros-args", "--params-file", str(path)],
                )
                try:
                    where = f"{path.name}: {node.get_fully_qualified_name()}"
                    got = _owned(node.config.scenario, role)
                    assert got == _owned(sf.scenario, role), where
                    assert node.config.scenario.run.dt == sf.scenario.run.dt, where
                    assert _in_use(node, role) == _expected_in_use(sf.scenario, role), where
                    checked.add((sf.model, role))
                finally:
                    node.destroy_node()
    finally:
        ctx.try_shutdown()
    assert len(checked) == 8, checked  # fjm, class1: 3 nodes each; usv: 2


def _with_plain_key(tmp_path: Path, role: str) -> Path:
    """fjm_smo_hsmc with the ``role`` section keyed ``role:`` (root namespace only)."""
    doc = yaml.safe_load((CONFIG / "fjm_smo_hsmc.yaml").read_text(encoding="utf-8"))
    doc[role] = doc.pop(f"/**/{role}")
    path = tmp_path / f"plain_{role}.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


def test_node_without_its_section_refuses_to_start(tmp_path: Path) -> None:
    """No section for the node: exit 2, one line naming the file and the section."""
    cmds: dict[str, list[str]] = {}
    files: dict[str, Path] = {}
    for role in ("plant", "observer", "controller"):
        files[role] = _with_plain_key(tmp_path, role)
        cmds[role] = node_cmd(role, "-r", "__ns:=/robot1", "--params-file", str(files[role]))
        cmds[f"{role}-nofile"] = node_cmd(role, "-r", "__ns:=/robot1")
    done = run_many(cmds, tmp_path, timeout=START_TIMEOUT)
    for name, p in done.items():
        role = name.split("-")[0]
        assert p.returncode == 2, f"{name}: exit {p.returncode}\n{p.stderr}"
        assert "Traceback" not in p.stderr, p.stderr
        lines = message_lines(p.stderr)
        assert len(lines) == 1, p.stderr
        line = lines[0]
        assert line.startswith(f"{role}_node: error: "), line
        assert f"'/**/{role}:'" in line and f"/robot1/{role}" in line, line
        assert "allow_defaults" in line, line
        if name == role:
            assert str(files[role]) in line, line
            assert f"'{role}:' does not match" in line, line
        else:
            assert "no --params-file" in line, line


def test_allow_defaults_starts_on_the_defaults(
    children: tuple[dict[str, str], Probe, list[Any]], tmp_path: Path
) -> None:
    """``-p allow_defaults:=true``: the node starts although its section did not apply."""
    env, probe, procs = children
    path = _with_plain_key(tmp_path, "observer")
    for ns, extra in (("/a", ["--params-file", str(path)]), ("/b", [])):
        cmd = node_cmd("observer", "-r", f"__ns:={ns}", *extra, "-p", "allow_defaults:=true")
        procs.append(
            subprocess.Popen(
                cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
            )
        )
    for ns in ("/a", "/b"):
        got = probe.get(f"{ns}/observer", ["type", "allow_defaults", "model"], procs)
        # the defaults (the paper's proposed PBSMO), not the file's SMO section
        assert got == {"type": "pbsmo", "allow_defaults": True, "model": "fjm"}, ns


def test_command_line_parameters_win_over_the_file(
    children: tuple[dict[str, str], Probe, list[Any]],
) -> None:
    """``-p name:=v`` (and ``-p node:name:=v``) after ``--params-file`` beat the node section.

    rcl alone lets the file's node section win over a plain ``-p`` (which it files
    under ``/**``); the nodes put the command line back on top.
    """
    env, probe, procs = children
    scenario = str(CONFIG / "fjm_smo_hsmc.yaml")
    runs = {
        "/p/plant": node_cmd(
            "plant", "-r", "__ns:=/p", "--params-file", scenario, "-p", "duration:=5.0"
        ),
        "/c/controller": node_cmd(
            "controller", "-r", "__ns:=/c", "--params-file", scenario,
            "-p", "k1:=3.0", "-p", "controller:k2:=2.5", "-p", "plant:k2:=7.0",
            "-p", "alpha:=1.0", "-p", "alpha:=2.0",
        ),
    }  # fmt: skip
    for cmd in runs.values():
        procs.append(
            subprocess.Popen(
                cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
            )
        )
    sf = load_scenario(scenario)
    assert sf.sections["plant"]["duration"] == 30.0 and sf.sections["controller"]["k1"] == 1.15
    assert probe.get("/p/plant", ["duration", "mode"], procs) == {
        "duration": 5.0,
        "mode": "lockstep",
    }
    got = probe.get("/c/controller", ["k1", "k2", "alpha", "type", "beta"], procs)
    assert got == {"k1": 3.0, "k2": 2.5, "alpha": 2.0, "type": "hsmc", "beta": 3.8}


def test_help_and_descriptors_speak_ros() -> None:
    """``--help`` names ROS parameter types only; scenario bounds are text, not rclpy ranges."""
    from ums_control.params import node_specs, specs_for
    from ums_control.ros import param_declare
    from ums_control.ros import params as rp

    ros_types = {"bool", "integer", "double", "string", "double_array", "string_array"}
    for model, section in (("fjm", "plant"), ("fjm", "observer"), ("usv", "controller")):
        text = rp.describe_parameters(model, section)
        kinds = {ln.split()[1] for ln in text.splitlines() if ln.startswith("  ") and ln[2] != " "}
        assert kinds and kinds <= ros_types, kinds - ros_types
        for spec in specs_for(model, section).values():
            d = param_declare.descriptor(spec)
            assert not d.floating_point_range and not d.integer_range, spec.name
            if spec.positive:
                assert "> 0" in d.additional_constraints, spec.name
        # a node's own bounded rows are rclpy ranges, as they were (rclpy answers first)
        own = node_specs(model, section)
        d = param_declare.descriptor(own["qos_depth"])
        assert [(r.from_value, r.to_value) for r in d.integer_range] == [(1, 2**63 - 1)]


def test_docs_list_the_status_fields() -> None:
    """docs/ros.md names the status fields exactly as ``layout.dim[0].label`` carries them."""
    from ums_control import interface as itf

    readme = (REPO / "docs" / "ros.md").read_text(encoding="utf-8")
    for fields in (itf.FJM_STATUS_FIELDS, itf.USV_STATUS_FIELDS):
        assert f"`{itf.status_label(fields)}`" in readme
