"""Errors of the bag layer: :class:`BagError`, :class:`BagSignalsError`, one-line formatting."""

from __future__ import annotations

__all__ = ["BagError", "BagSignalsError", "one_line"]


class BagError(Exception):
    """A bag cannot be written, read or decoded; the message names the path and the fault."""


class BagSignalsError(ValueError):
    """A bag cannot be turned into signals (one line naming the bag and the reason)."""


def one_line(err: BaseException) -> str:
    """Exception as ``Type: message`` on one line."""
    text = " ".join(str(err).split()) or "(no details)"
    if len(text) > 300:
        text = text[:297] + "..."
    return f"{type(err).__name__}: {text}"
