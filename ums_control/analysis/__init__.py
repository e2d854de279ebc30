"""``analysis/``: what a run shows — metrics reports, the paper's figures, comparisons.

* :mod:`.report` — :func:`.report.report` of ``.npz`` runs and bags: ``metrics.json``, a
  Table-2-style ``table.md`` (:mod:`.report_table`), the figures, ``report.md`` (its
  verdict: :mod:`.report_verdict`);
* :mod:`.run_files` — :func:`load_run` of an ``.npz`` or a bag; :mod:`.run_json` —
  :func:`metrics_json`, the one JSON shape of a run's metrics;
* :mod:`.figures` — the paper's Figs. 3-8 and 10-12 (matplotlib, imported only when
  a figure is drawn);
* :mod:`.reobserve` — another scenario's observer re-run on a bag's measurements;
* :mod:`.engines` — MuJoCo's FJM against ours (``ums-control compare-engines``).

Imports: ``core``, ``systems``, ``config``, ``interface``, ``bag``; never ``rclpy``.
"""

from .report import ReportResult
from .run_files import RunLoadError, load_run
from .run_json import metrics_json

__all__ = ["ReportResult", "RunLoadError", "load_run", "metrics_json"]
