"""``cli/``: the ``ums-control`` command line — arguments in, what each command prints out.

* :mod:`.main` — :func:`main` and :func:`build_parser`: the offline commands
  (``simulate``, ``check-gains``, ``compare-engines``, ``report``, ``reproduce``,
  ``scenarios``), the studies (``montecarlo``, ``sweep``, ``tune``, ``robustness``) and
  ``benchmark``;
* :mod:`.ros` — the ROS 2 commands ``run``, ``replay``, ``reobserve``, ``demo``.

Each command imports what it uses inside its handler, so ``ums-control --help`` and
``simulate --json`` load neither ROS, nor matplotlib, nor the bag readers.
``python -m ums_control.cli`` is ``ums-control``.

Imports: ``core``, ``config``, ``interface``, ``markers``, ``bag``, ``analysis``,
``studies``, ``system``, ``ros``, ``bench``.
"""

from .main import build_parser, main

__all__ = ["build_parser", "main"]
