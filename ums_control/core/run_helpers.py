"""Pieces every offline closed-loop run shares (docs/design.md §3).

Initial states of a single or batched run, the optional progress bar, recorded rows →
signal arrays of shape (N+1,) or (N+1, B), and the run's meta (scenario, dt, duration,
disturbance, seed(s), scheme).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ._ops import Real
from .scenario import RunSettings, Scenario
from .sim_result import Signal

if TYPE_CHECKING:
    from .class1_sim import Class1Scenario


def _progress(total: int, enabled: bool, desc: str) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="sample", unit_scale=True, leave=False)


def _initial(values: Sequence[float], batch: int | None) -> list[Real]:
    if batch is None:
        return [float(v) for v in values]
    return [np.full(batch, float(v)) for v in values]


def _columns(rows: list[Any], batch: int | None) -> Signal:
    """Rows of component tuples -> array (N+1, ncols) or (N+1, ncols, B)."""
    if batch is None:
        return np.asarray(rows, dtype=float)
    return np.asarray([[np.broadcast_to(c, (batch,)) for c in row] for row in rows], dtype=float)


def _series(rows: list[Any], batch: int | None) -> Signal:
    """Rows of scalars -> array (N+1,) or (N+1, B)."""
    if batch is None:
        return np.asarray(rows, dtype=float)
    return np.asarray([np.broadcast_to(v, (batch,)) for v in rows], dtype=float)


def _meta(
    scenario: Scenario | Class1Scenario, run: RunSettings, seeds: Sequence[int] | None
) -> dict[str, Any]:
    return {
        "scenario": scenario.name,
        "dt": run.dt,
        "duration": run.duration,
        "disturbance": run.disturbance,
        "disturbance_scale": run.disturbance_scale,
        "seed": run.seed if seeds is None else [int(s) for s in seeds],
        "scheme": "docs/design.md §3: controller on x̂_k, Euler observer, RK4 plant, ZOH",
    }
