"""``python -m ums_control.cli``: the ``ums-control`` command line."""

import sys

from .main import main

sys.exit(main())
