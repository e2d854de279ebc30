"""The parameter table (:mod:`ums_control.params`): one row per parameter and node, its checks.

The value checks of the nodes' own rows (formerly ``check_ros_value``) are the table's
:func:`~ums_control.params.check_value`; these are the checks only those rows use.
"""

from __future__ import annotations

from collections import Counter

import pytest

from ums_control.params import (
    NODE_ROWS,
    SCHEMA,
    check_value,
    node_specs,
    recorder_specs,
    specs_for,
)
from ums_control.systems import ConfigError, registered, system_for


def rows_of(model: str, node: str) -> list[str]:
    """Names of every row of SCHEMA that ``node`` of ``model`` declares (duplicates kept)."""
    system = system_for(model)
    return [
        s.name
        for s in SCHEMA
        if s.declared_by(node)
        and s.name not in system.param_omit
        and (not s.models or system.param_tag in s.models)
    ]


@pytest.mark.parametrize("model", registered())
def test_a_node_has_one_row_per_name(model: str) -> None:
    """No name has two rows for one model and node (a dict would keep one silently)."""
    for node in (*system_for(model).node_roles, "recorder"):
        twice = [n for n, k in Counter(rows_of(model, node)).items() if k > 1]
        assert not twice, (model, node, twice)
        if node != "recorder":
            assert not set(specs_for(model, node)) & set(node_specs(model, node)), node


def test_the_nodes_own_rows_are_not_in_a_scenario() -> None:
    assert all(not s.scenario for s in NODE_ROWS)
    assert {s.name for s in SCHEMA if s.scenario}.isdisjoint(recorder_specs())


def test_joint_names_must_be_distinct_non_empty_names() -> None:
    spec = node_specs("fjm", "controller")["joint_names"]
    assert check_value(spec, ("m", "l"), "c: joint_names") == ["m", "l"]
    for bad in (["m", "m"], ["m", ""], ["m"], ["a", "b", "c"]):
        with pytest.raises(ConfigError, match=r"^c: joint_names: expected 2 distinct, non-empty"):
            check_value(spec, bad, "c: joint_names")


def test_integer_rows_have_both_bounds() -> None:
    spec = node_specs("fjm", "plant")["realtime_priority"]
    assert check_value(spec, 99, "p: realtime_priority") == 99
    with pytest.raises(ConfigError, match=r"^p: realtime_priority: must be <= 99, got 100$"):
        check_value(spec, 100, "p: realtime_priority")
    with pytest.raises(ConfigError, match=r"^p: realtime_priority: must be >= 0, got -1$"):
        check_value(spec, -1, "p: realtime_priority")


def test_recorder_rows_check_choices_and_bounds() -> None:
    rec = recorder_specs()
    with pytest.raises(ConfigError, match=r"^recorder: take: 'poll' is not one of drain, exec"):
        check_value(rec["take"], "poll", "recorder: take")
    with pytest.raises(ConfigError, match=r"^recorder: qos_depth: must be >= 1, got 0$"):
        check_value(rec["qos_depth"], 0, "recorder: qos_depth")
    with pytest.raises(ConfigError, match=r"must be finite"):
        check_value(rec["take_period"], float("inf"), "recorder: take_period")
