"""What cannot run the disturbance observer's compensation (extension, not in the paper;
docs/design.md §1.6) refuses it in one line, exit 2 — never ignores it.

* ``check-gains``: its closed forms are the paper's law;
* ``simulate`` of a file compensating without the observer's estimates.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from _cli import one_line_error
from _repo import REPO

from ums_control import cli

ROBUST = REPO / "config" / "fjm_robust.yaml"


def test_check_gains_refuses_the_compensation(capsys: Any) -> None:
    code = cli.main(["check-gains", str(ROBUST)])
    _, err = capsys.readouterr()
    assert code == 2
    one_line_error(err, "disturbance_compensation", "docs/design.md §1.6")


def test_simulate_refuses_compensation_without_the_observer(tmp_path: Path, capsys: Any) -> None:
    doc = yaml.safe_load(ROBUST.read_text(encoding="utf-8"))
    doc["/**/observer"]["ros__parameters"]["disturbance_gain"] = [0.0, 0.0]
    path = tmp_path / "no_observer.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    code = cli.main(["simulate", str(path), "--duration", "0.01"])
    _, err = capsys.readouterr()
    assert code == 2
    one_line_error(err, "disturbance_gain > 0", "docs/design.md §1.6")
