"""One recorded message of a bag: :class:`BagMessage` and its (lenient) CDR decoding.

Also :func:`ros_timestamp_ns`, a ``builtin_interfaces/msg/Time`` in nanoseconds.
"""

from __future__ import annotations

import operator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .errors import BagError, one_line
from .record import jazzy_typestore

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

__all__ = ["BagMessage", "ros_timestamp_ns"]


def ros_timestamp_ns(sec: int, nanosec: int) -> int:
    """Convert a ``builtin_interfaces/msg/Time`` (``sec``, ``nanosec``) to nanoseconds.

    Parameters
    ----------
    sec : int
        Whole seconds.
    nanosec : int
        Nanoseconds, ``0 <= nanosec < 1_000_000_000``.

    Returns
    -------
    int
        ``sec * 1_000_000_000 + nanosec``.

    Raises
    ------
    ValueError
        If ``nanosec`` is out of range.
    """
    sec = operator.index(sec)
    nanosec = operator.index(nanosec)
    if not 0 <= nanosec < 1_000_000_000:
        msg = f"nanosec must be in [0, 1e9), got {nanosec}"
        raise ValueError(msg)
    return sec * 1_000_000_000 + nanosec


@dataclass(frozen=True)
class BagMessage:
    """One recorded message.

    Attributes
    ----------
    topic : str
        Topic name.
    msgtype : str
        ROS 2 type name, e.g. ``"sensor_msgs/msg/JointState"``.
    timestamp_ns : int
        Log (receive) time in nanoseconds.
    rawdata : bytes
        The serialized CDR bytes exactly as recorded.
    typestore : Typestore or None
        Typestore used by :meth:`decode` (the bag's embedded definitions); ``None``
        means rosbags' ROS 2 Jazzy store.
    """

    topic: str
    msgtype: str
    timestamp_ns: int
    rawdata: bytes
    typestore: Typestore | None = field(default=None, repr=False, compare=False)
    _decoded: Any = field(default=None, init=False, repr=False, compare=False)

    def decode(self, *, strict: bool = False) -> Any:
        """Deserialize :attr:`rawdata` (cached after the first call).

        Parameters
        ----------
        strict : bool, optional
            Reject trailing bytes beyond CDR padding (rosbags' own check). By default
            they are ignored, as ROS 2 itself does: ``rclpy.serialization.
            serialize_message`` with rmw_fastrtps returns buffers padded to the
            *estimated* size, which rosbags' strict check refuses.

        Returns
        -------
        object
            The rosbags message object.

        Raises
        ------
        BagError
            If the bytes do not deserialize as :attr:`msgtype`.
        """
        if self._decoded is not None and not strict:
            return self._decoded
        store = self.typestore if self.typestore is not None else jazzy_typestore()
        try:
            message = store.deserialize_cdr(self.rawdata, self.msgtype)
        except Exception as err:  # noqa: BLE001
            message = None if strict else _deserialize_lenient(store, self.rawdata, self.msgtype)
            if message is None:
                text = (
                    f"cannot decode {self.msgtype} on {self.topic!r} at "
                    f"t={self.timestamp_ns} ns ({one_line(err)})"
                )
                raise BagError(text) from None
        object.__setattr__(self, "_decoded", message)
        return message


def _deserialize_lenient(store: Typestore, rawdata: bytes, msgtype: str) -> object | None:
    """CDR deserialization ignoring trailing bytes; ``None`` if it still fails."""
    if len(rawdata) < 4 or rawdata[:2] not in (b"\x00\x00", b"\x00\x01"):
        return None
    try:
        msgdef = store.get_msgdef(msgtype)
        func = msgdef.deserialize_cdr_le if rawdata[1] else msgdef.deserialize_cdr_be
        message, _ = func(memoryview(rawdata)[4:], 0, msgdef.cls, store)
    except Exception:  # noqa: BLE001
        return None
    return message
