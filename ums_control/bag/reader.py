"""Reading and verifying a rosbag2/MCAP bag with rosbags and mcap (no rclpy).

Every reader here first calls :func:`check_bag`: it verifies each CRC the file
carries (mcap's stream reader, ``validate_crcs=True``, plus the summary CRC, which that
reader skips) and that ``metadata.yaml``, the MCAP summary statistics and the message
indexes state the same message count per topic; :func:`read_messages` then checks
what it read against those counts. A damaged bag thus raises a one-line
:class:`~ums_control.bag.errors.BagError` instead of loading with wrong numbers; a bag
salvaged by :func:`~ums_control.bag.salvage.recover_mcap` loads, marked ``incomplete``
(:attr:`BagCheck.incomplete`).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from .check import BagCheck, _any_reader, check_bag
from .errors import BagError, one_line
from .message import BagMessage

__all__ = [
    "read_messages",
    "read_parameters",
    "topic_counts",
]


def read_messages(
    path: Path | str, topics: Sequence[str] | None = None, *, checked: BagCheck | None = None
) -> Iterator[BagMessage]:
    """Iterate over a bag's messages in log-time order.

    The bag is verified (:func:`check_bag`) eagerly, so a broken bag raises here, not
    at the first ``next()``; at the end of the iteration the number of messages read
    per topic is compared with the verified counts.

    Parameters
    ----------
    path : Path or str
        Bag directory.
    topics : Sequence[str], optional
        Only these topics (names absent from the bag yield nothing); ``None`` for all.
    checked : BagCheck, optional
        The result of :func:`check_bag` for this bag, to skip verifying it again.

    Returns
    -------
    Iterator[BagMessage]
        Messages with raw CDR bytes; call :meth:`BagMessage.decode` for the object.

    Raises
    ------
    BagError
        Missing, invalid or damaged bag; corrupt data or a count that does not match
        met while iterating.
    """
    if isinstance(topics, str):
        topics = [topics]
    check = checked if checked is not None else check_bag(path)
    return _iter_messages(check, None if topics is None else frozenset(topics))


def _iter_messages(check: BagCheck, topics: frozenset[str] | None) -> Iterator[BagMessage]:
    bag = check.path
    read: dict[str, int] = {}
    with _any_reader(bag) as reader:
        conns = reader.connections
        if topics is not None:
            conns = [x for x in conns if x.topic in topics]
            if not conns:
                return
        store = reader.typestore
        try:
            for conn, stamp, raw in reader.messages(connections=conns):
                read[conn.topic] = read.get(conn.topic, 0) + 1
                yield BagMessage(conn.topic, conn.msgtype, stamp, bytes(raw), store)
        except BagError:
            raise
        except Exception as err:  # noqa: BLE001
            msg = f"{bag}: corrupt bag data ({one_line(err)})"
            raise BagError(msg) from None
    for topic in sorted({c.topic for c in conns}):
        want, have = check.counts.get(topic, 0), read.get(topic, 0)
        if have != want:
            msg = f"{bag}: read {have} messages on {topic}, the bag counts {want} (damaged bag)"
            raise BagError(msg)


def topic_counts(path: Path | str) -> dict[str, int]:
    """Message count per topic (topics without messages included, with 0).

    Parameters
    ----------
    path : Path or str
        Bag directory.

    Returns
    -------
    dict[str, int]
        Topic name to number of messages, verified by :func:`check_bag`.

    Raises
    ------
    BagError
        Missing, invalid or damaged bag.
    """
    return check_bag(path).counts


def read_parameters(path: Path | str) -> dict[str, Any]:
    """Return the run's parameter dict embedded in a bag.

    Read from the ``ums_control`` MCAP metadata record, else from ``metadata.yaml``
    ``custom_data``; the bag is verified first (:func:`check_bag`).

    Parameters
    ----------
    path : Path or str
        Bag directory.

    Returns
    -------
    dict[str, Any]
        The nested parameter dict given to :class:`~ums_control.bag.writer.BagWriter`.

    Raises
    ------
    BagError
        Missing, invalid or damaged bag, or no parameters stored.
    """
    return check_bag(path).parameters()
