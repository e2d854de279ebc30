"""What the ``ums-control`` commands share: exit statuses, JSON out, warnings, number format.

The statuses are documented in docs/offline.md, "Exit codes".

Imports: ``config``, ``analysis`` (inside :func:`write_json`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import args as num

EXIT_OK = 0
"""Done; a verdict passed."""
EXIT_FAILED = 1
"""A verdict failed (``check-gains``' overall FAIL), or ``tune`` refused to write."""
EXIT_USAGE = 2
"""A bad argument or configuration: one line on stderr, nothing started."""
EXIT_INTERRUPTED = 130
"""Ctrl-C: what finished is written."""


def write_json(path: str, data: Any) -> None:
    """``data`` as JSON into ``path``; ``-``: stdout (then nothing else goes there)."""
    from ..analysis.run_json import dumps

    text = dumps(data)
    if path == "-":
        print(text)
    else:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(text + "\n", encoding="utf-8")


def one_sample(sf: Any, args: argparse.Namespace, *options: str) -> None:
    """Refuse (exit 2) any of the duration ``options`` given shorter than one sample."""
    for option in options:
        value = getattr(args, option.removeprefix("--").replace("-", "_"))
        num.at_least_one_sample(str(sf.path), option, value, None, sf.scenario.run.dt)


def warn(msgs: Sequence[str]) -> None:
    """Each message as one ``warning:`` line on stderr."""
    for m in msgs:
        print(f"warning: {m}", file=sys.stderr)


def fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    return "null" if v is None else str(v)
