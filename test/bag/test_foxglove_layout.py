"""The shipped Foxglove layouts (``resource/foxglove/``) open a recorded bag.

Each layout must parse as a Foxglove layout (``configById``, a ``layout`` tree naming
only configured panels), show the 3D view of the markers, the plots and the
diagnostics, and name only topics and message paths that exist in a demo bag of its
model, resolved on the decoded messages; a ``controller/status.data[i]`` series must
be labelled with the status field i it plots.
"""

from __future__ import annotations

import importlib.util
import json
import re
from collections.abc import Iterator
from typing import Any

import pytest
from _demo_bags import demo_bag
from _repo import REPO

from ums_control import interface as itf
from ums_control.systems import system_for

LAYOUTS = REPO / "resource" / "foxglove"
SCENARIOS = {"fjm": "fjm_pbsmo_pbhsmc", "usv": "usv_pbhsmc"}
ros = pytest.mark.skipif(
    importlib.util.find_spec("rclpy") is None, reason="rclpy is not importable (no ROS 2 Jazzy)"
)
_STEP = re.compile(r"\.([A-Za-z_]\w*)|\[(-?\d+)\]")


def _layout(model: str) -> dict[str, Any]:
    return json.loads((LAYOUTS / f"ums_control_{model}.json").read_text(encoding="utf-8"))


def _leaves(tree: Any) -> Iterator[str]:
    if isinstance(tree, str):
        yield tree
        return
    assert set(tree) >= {"first", "second", "direction"}, tree
    assert tree["direction"] in ("row", "column")
    yield from _leaves(tree["first"])
    yield from _leaves(tree["second"])


def _panels(doc: dict[str, Any], kind: str) -> list[dict[str, Any]]:
    return [cfg for pid, cfg in doc["configById"].items() if pid.split("!")[0] == kind]


def _split(path: str, topics: set[str]) -> tuple[str, str]:
    """(topic, field path) of a message path: the longest recorded topic it starts with."""
    hits = [t for t in topics if path == t or path.startswith(t + ".")]
    assert hits, f"{path!r} names no topic of the bag ({sorted(topics)})"
    topic = max(hits, key=len)
    return topic, path[len(topic) :]


def _resolve(msg: Any, fields: str) -> Any:
    pos, value = 0, msg
    while pos < len(fields):
        m = _STEP.match(fields, pos)
        assert m is not None, f"cannot parse {fields[pos:]!r}"
        if m.group(1) is not None:
            assert hasattr(value, m.group(1)), f"no field {m.group(1)!r} in {fields!r}"
            value = getattr(value, m.group(1))
        else:
            i = int(m.group(2))
            assert -len(value) <= i < len(value), f"index {i} out of {len(value)} in {fields!r}"
            value = value[i]
        pos = m.end()
    return value


def test_layouts_parse_and_are_installed() -> None:
    assert sorted(p.name for p in LAYOUTS.glob("*.json")) == [
        "ums_control_fjm.json",
        "ums_control_usv.json",
    ]
    setup = (REPO / "setup.py").read_text(encoding="utf-8")
    assert '"resource/foxglove/*.json"' in setup  # shipped as data_files
    for model in SCENARIOS:
        doc = _layout(model)
        assert set(doc) >= {"configById", "layout", "globalVariables", "userNodes"}
        assert sorted(_leaves(doc["layout"])) == sorted(doc["configById"])
        (three,) = _panels(doc, "3D")
        marker_frame = itf.FJM_MARKER_FRAME if model == "fjm" else itf.USV_MARKER_FRAME
        assert three["followTf"] == marker_frame
        assert three["topics"] == {"/" + itf.TOPIC_MARKERS: {"visible": True}}
        assert len(_panels(doc, "Plot")) == 3
        (diag,) = _panels(doc, "DiagnosticSummary")
        assert diag["topicToRender"] == itf.TOPIC_DIAGNOSTICS


@ros
@pytest.mark.slow
@pytest.mark.parametrize("model", sorted(SCENARIOS))
def test_layout_names_only_what_a_demo_bag_has(model: str) -> None:
    from ums_control.bag import read_messages, topic_counts

    bag = demo_bag(SCENARIOS[model])
    topics = {t for t, n in topic_counts(bag).items() if n > 0}
    doc = _layout(model)
    named: set[str] = set()
    for three in _panels(doc, "3D"):
        named |= set(three["topics"])
    for diag in _panels(doc, "DiagnosticSummary"):
        named.add(diag["topicToRender"])
    assert named <= topics, named - topics
    first: dict[str, Any] = {}
    fields = system_for(model).status_fields
    series = [s for plot in _panels(doc, "Plot") for s in plot["paths"]]
    for s in series:
        topic, path = _split(s["value"], topics)
        if topic not in first:
            first[topic] = next(iter(read_messages(bag, [topic]))).decode()
        value = _resolve(first[topic], path)
        assert isinstance(value, float), (s["value"], value)
        assert s["timestampMethod"] == "receiveTime"  # log time = sample time in our bags
        m = re.fullmatch(r"\.data\[(\d+)\]", path)
        if topic == "/" + itf.TOPIC_STATUS and m:
            assert s["label"].split()[0] == fields[int(m.group(1))], s
    plotted = {s["value"] for s in series}
    if model == "fjm":  # the link angle against its reference, the torque, S
        assert {"/joint_states.position[1]", "/controller/status.data[10]"} <= plotted
        assert "/effort_controller/commands.data[0]" in plotted
        assert f"/controller/status.data[{fields.index('S')}]" in plotted
    else:
        assert {"/cmd_wrench.wrench.force.x", "/cmd_wrench.wrench.torque.z"} <= plotted
        assert f"/controller/status.data[{fields.index('S1')}]" in plotted
