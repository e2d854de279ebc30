"""The registry of systems: shipped ones, lookups, and plug-ins under ``ums_control.systems``.

The plug-in tests stand in for an installed package with a made-up entry point
(``importlib.metadata.entry_points`` patched), so nothing is installed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from typing import Any

import pytest

from ums_control.systems import ENTRY_POINT_GROUP, SYSTEMS, ConfigError, registry, system_for
from ums_control.systems.fjm import FJM


class FakeEntryPoint:
    """What ``importlib.metadata.entry_points(group=...)`` yields, as far as we use it."""

    def __init__(self, name: str, obj: Any) -> None:
        self.name, self.value, self._obj = name, f"toy_pkg:{name}", obj

    def load(self) -> Any:
        if isinstance(self._obj, Exception):
            raise self._obj
        return self._obj


@pytest.fixture
def plugins(monkeypatch: pytest.MonkeyPatch) -> Iterator[list[FakeEntryPoint]]:
    found: list[FakeEntryPoint] = []

    def entry_points(*, group: str) -> list[FakeEntryPoint]:
        assert group == ENTRY_POINT_GROUP
        return found

    before = dict(SYSTEMS)
    monkeypatch.setattr(registry.importlib.metadata, "entry_points", entry_points)
    monkeypatch.setattr(registry, "_loaded_entry_points", False)
    yield found
    SYSTEMS.clear()
    SYSTEMS.update(before)


def test_the_shipped_systems_answer_what_the_layers_ask() -> None:
    fjm, usv = system_for("fjm"), system_for("usv")
    assert fjm.node_roles == ("plant", "observer", "controller") and fjm.has_observer
    assert usv.node_roles == ("plant", "controller") and not usv.has_observer
    assert [role for role, _, _ in usv.node_topics] == list(usv.node_roles)
    assert fjm.make_disturbance("nominal").value(0.0, 0) == (0.0, 0.0)
    with pytest.raises(ValueError, match="'nominal' is not defined for the Surface vessel"):
        usv.make_disturbance("nominal")


def test_a_plugin_registers_a_system_lazily(plugins: list[FakeEntryPoint]) -> None:
    toy = dataclasses.replace(FJM, name="toy", title="Toy")
    plugins.append(FakeEntryPoint("toy", lambda: toy))  # a function returning one counts
    assert "toy" not in SYSTEMS  # not loaded before a name is missed
    assert system_for("toy") is toy
    assert "toy" in registry.registered()


@pytest.mark.parametrize(
    ("obj", "message"),
    [
        (ImportError("No module named 'toy_pkg'"), "cannot load: No module named 'toy_pkg'"),
        (42, "is not a SystemDescription"),
        (dataclasses.replace(FJM, name="other"), "describes system 'other', not 'toy'"),
    ],
)
def test_a_broken_plugin_is_one_line_naming_it(
    plugins: list[FakeEntryPoint], obj: Any, message: str
) -> None:
    plugins.append(FakeEntryPoint("toy", obj))
    with pytest.raises(ConfigError) as info:
        system_for("toy")
    text = str(info.value)
    assert "\n" not in text and "entry point toy = toy_pkg:toy" in text and message in text
