"""``analysis/``: what a run shows — metrics reports, the paper's figures, comparisons.

* :mod:`.report` — :func:`.report.report` of ``.npz`` runs and bags: ``metrics.json``, a
  Table-2-style ``table.md``, the figures, ``report.md``; :func:`metrics_json`, the
  one JSON shape of a run's metrics;
* :mod:`.figures` — the paper's Figs. 3-8 and 10-12 (matplotlib, imported only when
  a figure is drawn);
* :mod:`.reobserve` — another scenario's observer re-run on a bag's measurements;
* :mod:`.engines` — MuJoCo's FJM against ours (``ums-control compare-engines``).

Imports: ``core``, ``systems``, ``config``, ``interface``, ``bag``; never ``rclpy``.
"""

from .report import ReportResult, RunLoadError, load_run, metrics_json

__all__ = ["ReportResult", "RunLoadError", "load_run", "metrics_json"]
