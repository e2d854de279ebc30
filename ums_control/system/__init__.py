"""``system/``: a whole system of nodes — the node table, the launcher, the demo.

* :mod:`.nodes` — which nodes a model has, what each publishes and subscribes and
  with which parameters it starts (:func:`prepare_run`), shared by the launcher and
  ``launch/ums_control.launch.py``;
* :mod:`.launcher` — :func:`~.launcher.run_system` (``ums-control run``): the nodes as separate
  processes on a private domain, stopped in order, the bag closed (or salvaged); it runs
  as the state machine of :mod:`.run_states`, with :mod:`.processes` (domain,
  environment, start and signals of a node process), :mod:`.stopping` (the stop order)
  and :mod:`.run_report` (the :class:`~.run_report.RunResult`, the bag's checks);
* :mod:`.demo` — ``ums-control demo``: both runs of a comparison and their report.

The nodes run as processes (``python -m ums_control.ros.<node>``); nothing here
imports them or rclpy. The package imports only the node table (the recorder node and the
command line's parser need it; the launcher is imported by what runs a system).

Imports: ``core``, ``systems``, ``config``, ``interface``, ``bag``, ``analysis``; never ``rclpy``.
"""

from .nodes import PACKAGE, NodeLaunch, RunPlan, prepare_run

__all__ = ["PACKAGE", "NodeLaunch", "RunPlan", "prepare_run"]
