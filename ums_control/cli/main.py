"""``ums-control``: :func:`main` runs a sub-command of :func:`~.parser.build_parser` and maps
what it raises to an exit status.

Sub-commands: ``simulate``, ``check-gains``, ``compare-engines``, ``report``, ``reproduce``,
``scenarios``, ``systems-table``, ``params-table`` (pure numpy, no ROS needed); the studies
``montecarlo``, ``sweep``, ``tune``, ``robustness`` (tasks on dask.distributed or in
process); and the ROS 2 ones ``run``, ``replay``, ``demo``, ``benchmark``, ``reobserve``.
Exit statuses (docs/offline.md, "Exit codes"): 0 done or a passing verdict, 1 a failing verdict
(``check-gains``) or a refused ``tune --write``, 2 a bad argument or configuration (one line
on stderr, nothing started), 130 interrupted, 141 stdout closed.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from ..config import ConfigError
from .common import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_USAGE
from .parser import build_parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ums-control`` console script."""
    args = build_parser().parse_args(argv)
    try:
        code = int(args.func(args))
        sys.stdout.flush()  # a reader gone (| head) fails here, not at interpreter exit
        return code
    except BrokenPipeError:  # exit 128 + SIGPIPE, quietly (standard library only)
        from ..ros.stop import stdout_closed

        return stdout_closed()
    except (ConfigError, ValueError, *BAD_PATH) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:  # on the way, not a path given: a full disk, a lost device
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


BAD_PATH = (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError)
"""What a wrong path given on the command line raises: exit 2 (a usage error)."""


if __name__ == "__main__":
    sys.exit(main())
