""":class:`MessageRejected` and the value checks every decoder shares (docs/design.md §7).

A decoder validates before it converts: a value that is not finite, an array of
the wrong length, raises :class:`MessageRejected` with a one-line reason, and the
nodes count and drop the message before it reaches any state.
"""

from __future__ import annotations

import array
import math
from collections.abc import Sequence
from typing import Any


class MessageRejected(ValueError):  # noqa: N818 - the name of the ROS interface spec
    """A message failed validation; ``reason`` is a one-line explanation.

    The nodes count such messages and drop them before they reach any state
    (docs/design.md §7: a rejected message never enters the observer or controller).
    """

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def finite(values: Sequence[float], what: str) -> tuple[float, ...]:
    """``values`` as floats; :class:`MessageRejected` naming ``what[i]`` if one is not finite."""
    out = tuple(float(v) for v in values)
    for i, v in enumerate(out):
        if not math.isfinite(v):
            raise MessageRejected(f"{what}[{i}] is not finite ({v})")
    return out


def finite_scalar(value: float, what: str) -> float:
    """``value`` as a float; :class:`MessageRejected` naming ``what`` if it is not finite."""
    v = float(value)
    if not math.isfinite(v):
        raise MessageRejected(f"{what} is not finite ({v})")
    return v


def float_array(current: Any, values: Sequence[float]) -> Any:
    """A float64 sequence of the kind the message already holds.

    rclpy messages hold ``array.array('d')`` (assigned without per-element
    checks); rosbags messages hold numpy arrays (their serialiser needs them).
    """
    if type(current).__module__ == "numpy":
        import numpy as np

        return np.asarray(values, dtype=np.float64)
    return array.array("d", values)


def one_value(msg: Any, what: str, note: str = "") -> float:
    """The single finite value of a one-value ``Float64MultiArray`` (``msg.data[0]``).

    Parameters
    ----------
    msg : Float64MultiArray-like
    what : str
        The message's name in the reason (``"setpoint"``, ``"effort command"``).
    note : str
        Appended to "expected 1" (``" (motor)"``).

    Raises
    ------
    MessageRejected
        Not exactly one value, or not finite.
    """
    data = msg.data
    if len(data) != 1:
        raise MessageRejected(f"{what} has {len(data)} values, expected 1{note}")
    return finite_scalar(data[0], what)
