"""``studies/``: Monte Carlo, parameter sweeps and robust gain tuning at scale.

Runs its tasks on ``dask.distributed`` (optional extra ``studies``) or in this process.

* :mod:`.vary` — ``--vary KEY=SPEC`` parsed and validated against the scenario schema,
  and the designs (random, grid, Latin hypercube);
* :mod:`.engine` — :class:`Backend`: in-process, a local Dask cluster or a scheduler;
* :mod:`.study` — :func:`montecarlo`, :func:`sweep`: runs → tasks → one table;
* :mod:`.outputs` — ``runs.csv``, ``summary.json``, histograms, heat maps;
* :mod:`.tune` — CMA-ES over controller and observer gains, worst case over conditions;
* :mod:`.robustness` — the robustness table of ``docs/studies.md`` (paper's vs tuned gains);
* :mod:`.leaderboard` — the robustness score of ``docs/robustness.md`` (every scheme under
  one perturbation set; extension, not in the paper).

Imports: ``core``, ``systems``, ``config``, ``params``, ``analysis`` (the metrics JSON);
never ``rclpy``.
"""

from .engine import Backend, MapResult
from .study import StudyResult, montecarlo, sweep
from .vary import Variation, parse_variation, parse_variations

__all__ = [
    "Backend",
    "MapResult",
    "StudyResult",
    "Variation",
    "montecarlo",
    "parse_variation",
    "parse_variations",
    "sweep",
]
