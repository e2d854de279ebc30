"""The benchmark's composed row (issue 25): the composed process must get its gains.

Before the fix the composed child called ``rclpy.init(args=[... --params-file ...])``
without recording the arguments, so every node looked for its section in ``sys.argv``
and stopped: "/plant: no --params-file given, so no section '/**/plant:' sets its gains".
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from ums_control.bench import lockstep as bench_lockstep


@pytest.mark.ros
def test_the_composed_row_is_measured(tmp_path: Path, ros_domain_id: int) -> None:
    out: dict[str, Any] = {}
    bench_lockstep._bare_composed(out, 0.5, ros_domain_id, tmp_path)
    assert "composed_error" not in out, out.get("composed_error")
    assert out["composed_samples"] > 0
    assert out["composed_sim_s_per_wall_s"] > 0
