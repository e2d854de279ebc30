"""``python -m ums_control.ros.runner``: the composed system, as documented before compose.

The entry point of the older command, kept apart from :mod:`ums_control.ros.runner`
so that the base of the nodes never imports the module that imports the nodes
(:mod:`ums_control.ros.compose`); nothing imports this module.
"""

from __future__ import annotations

import sys

from ..compose import compose_main

if __name__ == "__main__":
    sys.exit(compose_main())
