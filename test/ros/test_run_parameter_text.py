"""The parameter file of a run quotes the strings ROS 2 reads as booleans (no rclpy needed).

ROS 2's parser (YAML 1.1) reads an unquoted ``y``, ``N``, ``on`` … as a boolean; PyYAML
writes ``N`` and ``y`` bare. The two-mass file quotes ``effort_unit: "N"``, and its run file
(``ums_control.system.run_parameters``) must keep it quoted, or every node exits 2
(``system.effort_unit: expected a string``).
"""

from __future__ import annotations

import pytest
import yaml

from ums_control.system.run_parameters import parameter_file_text

WORDS = ("y", "Y", "n", "N", "yes", "No", "on", "OFF", "true", "False")


@pytest.mark.parametrize("word", WORDS)
def test_a_boolean_word_is_written_quoted_and_reads_back_as_the_string(word: str) -> None:
    text = parameter_file_text({"/**": {"ros__parameters": {"unit": word, "units": [word]}}})
    assert f"unit: '{word}'" in text and f"- '{word}'" in text
    back = yaml.safe_load(text)["/**"]["ros__parameters"]
    assert back == {"unit": word, "units": [word]}


def test_other_strings_stay_bare() -> None:
    text = parameter_file_text({"a": {"unit": "N m", "name": "Nm", "x": "mass2"}})
    assert "unit: N m" in text and "name: Nm" in text and "x: mass2" in text
