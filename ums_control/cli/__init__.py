"""``cli/``: the ``ums-control`` command line — arguments in, what each command prints out.

* :mod:`.main` — :func:`main`: runs a command, maps errors to exit statuses;
* :mod:`.parser` — :func:`build_parser`: every sub-command's options and handler;
* :mod:`.simulate`, :mod:`.check_gains` — those two commands (``--reference`` files);
* :mod:`.offline` — ``compare-engines``, ``systems-table``, ``params-table``, ``report``,
  ``reproduce``, ``benchmark``, ``scenarios``;
* :mod:`.studies` — the study handlers (``tune``, ``montecarlo``, ``sweep``,
  ``robustness``, ``torque-bound``, ``region``);
* :mod:`.ros` — the ROS 2 commands ``run``, ``replay``, ``reobserve``, ``demo``;
* :mod:`.args` — one checked argparse type per kind of number (exit 2 on a bad one);
* :mod:`.common` — the exit statuses (docs/offline.md, "Exit codes") and shared output.

Each command imports what it uses inside its handler, so ``ums-control --help`` and
``simulate --json`` load neither ROS, nor matplotlib, nor the bag readers.
``python -m ums_control.cli`` is ``ums-control``.

Imports: ``core``, ``systems``, ``params``, ``config``, ``interface``, ``markers``, ``bag``,
``analysis``, ``studies``, ``system``, ``ros``, ``bench``.
"""

from .main import main
from .parser import build_parser

__all__ = ["build_parser", "main"]
