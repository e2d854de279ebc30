"""Writing a rosbag2/MCAP bag with the ``mcap`` library's own writer (docs/design.md §8).

Bags are rosbag2 directories holding ``metadata.yaml`` (format version 9) and one
MCAP file, profile ``ros2``, message encoding ``cdr``, schema encoding ``ros2msg``,
message definitions from rosbags' ROS 2 Jazzy typestore.

:class:`BagWriter` writes the MCAP file with :class:`mcap.writer.Writer`: raw CDR bytes
in, one ``ros2msg`` schema per message type (the definition the typestore generates,
dependencies included), the ``ums_control`` parameter record
(:mod:`ums_control.bag.record`) right after the header, uncompressed 1 MiB chunks with
their message indexes, and on close the summary (schemas, channels, statistics, chunk
and metadata indexes), each with its CRC (chunks, data section, summary). Besides our
record it writes the ``rosbag2`` metadata record (``serialized_metadata``) as
rosbag2's MCAP plugin does, and ``metadata.yaml`` itself. A process killed before
:meth:`BagWriter.close` leaves the flushed chunks without a summary and no
``metadata.yaml``: :func:`ums_control.bag.salvage.recover_mcap` salvages them.

No rclpy: raw CDR bytes from ``raw=True`` subscriptions are written as they are.
"""

from __future__ import annotations

import contextlib
import operator
import os
import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Final

import yaml
from mcap.writer import LIBRARY_IDENTIFIER as MCAP_LIBRARY
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.interfaces import Qos
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos

from .errors import BagError, one_line
from .record import CUSTOM_DATA_PREFIX, METADATA_NAME, jazzy_typestore, metadata_record

if TYPE_CHECKING:
    from types import TracebackType

    from rosbags.typesys.store import Typestore

__all__ = ["ROSBAG2_VERSION", "BagWriter"]

ROSBAG2_VERSION: Final = 9
"""rosbag2 ``metadata.yaml`` format version written (Jazzy)."""
_CHUNK_SIZE: Final = 1024 * 1024
_MAX_TIMESTAMP: Final = 2**63 - 1
_IDL_MARK: Final = "=" * 80 + "\nIDL: "


def _parse_qos(qos_profiles: str | Sequence[Qos], topic: str) -> list[Qos]:
    """QoS profiles from a rosbag2 YAML string (list of dicts) or rosbags ``Qos`` objects."""
    if not isinstance(qos_profiles, str):
        return list(qos_profiles)
    if not qos_profiles.strip():
        return []
    try:
        items = yaml.safe_load(qos_profiles)
        if not isinstance(items, list):
            msg = "expected a YAML list of QoS profiles"
            raise TypeError(msg)
        return parse_qos(items)
    except Exception as err:  # noqa: BLE001 - any malformed profile is one error for the caller
        msg = f"topic {topic!r}: invalid offered QoS profiles ({one_line(err)})"
        raise BagError(msg) from None


def _dump(data: Any) -> str:
    """Block-style YAML, as rosbag2 writes ``metadata.yaml``."""
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True, default_flow_style=False)


@dataclass
class _Topic:
    """One rosbag2 connection (MCAP channel) of a :class:`BagWriter`."""

    topic: str
    msgtype: str
    qos: list[Qos]
    digest: str
    count: int = 0


class BagWriter:
    """Write a rosbag2/MCAP bag with the run's parameters embedded.

    Parameters
    ----------
    path : Path or str
        Bag directory to create; must not exist.
    parameters : Mapping[str, Any], optional
        The run's full nested parameter set (``{"plant": ..., "observer": ...,
        "controller": ..., "run": ...}``); YAML-safe builtins, numpy scalars/arrays are
        converted. Stored in the ``ums_control`` MCAP metadata record and in
        ``metadata.yaml`` ``custom_data``.
    description : str, optional
        Free text stored next to the parameters.
    typestore : Typestore, optional
        Typestore providing the message definitions; default rosbags' ROS 2 Jazzy store.
    extra_metadata : Mapping[str, str], optional
        Additional flat keys for the metadata record (e.g. a git revision).

    Notes
    -----
    Use as a context manager or call :meth:`open` / :meth:`close`. The bag is finalized
    (MCAP summary, ``metadata.yaml``) by :meth:`close`, also when the ``with`` body raises,
    so data recorded before an error is kept. Messages are buffered by the mcap writer
    in an in-memory chunk of about 1 MiB; call :meth:`flush` periodically when a crash
    must not lose more than the last flush interval (see
    :func:`~ums_control.bag.salvage.recover_mcap`). All methods are thread-safe.

    Examples
    --------
    >>> with BagWriter("run1", parameters={"run": {"rate_hz": 1000}}) as bag:  # doctest: +SKIP
    ...     cid = bag.add_topic("joint_states", "sensor_msgs/msg/JointState")
    ...     bag.write(cid, stamp_ns, raw_cdr_bytes)
    """

    def __init__(
        self,
        path: Path | str,
        parameters: Mapping[str, Any] | None = None,
        description: str = "",
        *,
        typestore: Typestore | None = None,
        extra_metadata: Mapping[str, str] | None = None,
    ) -> None:
        self._path = Path(path)
        self._record = metadata_record(parameters or {}, description, extra_metadata or {})
        self._typestore = typestore if typestore is not None else jazzy_typestore()
        self._file: IO[bytes] | None = None
        self._writer: McapWriter | None = None
        self._schemas: dict[str, int] = {}
        self._topics: dict[int, _Topic] = {}
        self._count = 0
        self._start = _MAX_TIMESTAMP
        self._end = 0
        self._state = "new"
        self._lock = threading.RLock()

    # -- properties ------------------------------------------------------------------

    @property
    def path(self) -> Path:
        """Bag directory."""
        return self._path

    @property
    def message_count(self) -> int:
        """Number of messages written so far."""
        return self._count

    @property
    def is_open(self) -> bool:
        """Whether the bag accepts topics and messages."""
        return self._state == "open"

    @property
    def _mcap_name(self) -> str:
        return f"{self._path.name}.mcap"

    # -- lifecycle -------------------------------------------------------------------

    def open(self) -> None:
        """Create the bag directory and start the MCAP file.

        The MCAP header and the ``ums_control`` metadata record are written to the file
        at once, so even a file torn by a crash carries the parameters.

        Raises
        ------
        BagError
            If the writer was opened before or the path exists.
        """
        with self._lock:
            if self._state != "new":
                msg = f"{self._path}: BagWriter is {self._state}; a writer opens only once"
                raise BagError(msg)
            if self._path.exists():
                msg = f"{self._path}: already exists, not overwriting"
                raise BagError(msg)
            try:
                self._path.mkdir(mode=0o755, parents=True)
                self._file = (self._path / self._mcap_name).open("xb")
                writer = McapWriter(
                    self._file,
                    chunk_size=_CHUNK_SIZE,
                    compression=CompressionType.NONE,
                    enable_crcs=True,
                    enable_data_crcs=True,
                )
                writer.start(profile="ros2", library=f"ums_control.bag; {MCAP_LIBRARY}")
                writer.add_metadata(METADATA_NAME, dict(self._record))
                self._file.flush()
            except Exception as err:  # noqa: BLE001
                msg = f"{self._path}: cannot create bag ({one_line(err)})"
                raise BagError(msg) from None
            self._writer = writer
            self._state = "open"

    def close(self) -> None:
        """Finalize the bag: MCAP summary and footer, ``metadata.yaml``.

        The mcap writer writes the summary (schemas, channels, statistics, chunk and
        metadata indexes, CRC); a ``rosbag2`` metadata record (``serialized_metadata``,
        as rosbag2's MCAP plugin writes it) precedes it. ``metadata.yaml`` is written
        last, atomically. Idempotent; a writer that was never opened just becomes closed.

        Raises
        ------
        BagError
            If finalizing fails.
        """
        with self._lock:
            if self._state != "open":
                self._state = "closed"
                return
            writer, self._writer = self._writer, None
            fh, self._file = self._file, None
            self._state = "closed"
            assert writer is not None and fh is not None
            try:
                info = self._bagfile_information()
                writer.add_metadata("rosbag2", {"serialized_metadata": _dump(info).strip()})
                writer.finish()  # type: ignore[no-untyped-call]
                fh.flush()
                os.fsync(fh.fileno())
                fh.close()
                meta = self._path / "metadata.yaml"
                tmp = meta.with_name("metadata.yaml.tmp")
                tmp.write_text(_dump({"rosbag2_bagfile_information": info}), encoding="utf-8")
                tmp.replace(meta)
            except Exception as err:  # noqa: BLE001
                with contextlib.suppress(Exception):
                    fh.close()
                msg = f"{self._path}: cannot finalize bag ({one_line(err)})"
                raise BagError(msg) from None

    def _bagfile_information(self) -> dict[str, Any]:
        """``rosbag2_bagfile_information`` (rosbag2 format version 9) of the bag so far."""
        start = self._start if self._count else 0
        duration = max(0, self._end - start) if self._count else 0
        return {
            "version": ROSBAG2_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": self._count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": item.topic,
                        "type": item.msgtype,
                        "serialization_format": "cdr",
                        "offered_qos_profiles": dump_qos_v9(item.qos),
                        "type_description_hash": item.digest,
                    },
                    "message_count": item.count,
                }
                for item in self._topics.values()
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self._mcap_name],
            "files": [
                {
                    "path": self._mcap_name,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration},
                    "message_count": self._count,
                }
            ],
            "custom_data": {CUSTOM_DATA_PREFIX + k: v for k, v in self._record.items()},
            "ros_distro": "jazzy",
        }

    def __enter__(self) -> BagWriter:
        self.open()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc_val: BaseException | None,
        exc_tb: TracebackType | None,
    ) -> None:
        if exc_val is None:
            self.close()
            return
        try:
            self.close()
        except Exception as err:  # noqa: BLE001 - keep the original exception primary
            add_note = getattr(exc_val, "add_note", None)
            if callable(add_note):
                add_note(f"BagWriter.close() also failed: {one_line(err)}")

    def _require_open(self) -> McapWriter:
        if self._state != "open" or self._writer is None:
            msg = f"{self._path}: BagWriter is {self._state}, not open"
            raise BagError(msg)
        return self._writer

    # -- topics and messages ---------------------------------------------------------

    def add_topic(self, topic: str, msgtype: str, qos_profiles: str | Sequence[Qos] = "") -> int:
        """Register a topic (one rosbag2 connection / MCAP channel).

        The message type's definition (``ros2msg``, with its dependencies, from the
        typestore) becomes the channel's schema, once per type.

        Parameters
        ----------
        topic : str
            Topic name as recorded, e.g. ``"joint_states"`` or ``"/fjm/joint_states"``.
        msgtype : str
            ROS 2 type name, e.g. ``"sensor_msgs/msg/JointState"``.
        qos_profiles : str or Sequence[Qos], optional
            Offered QoS profiles: a rosbag2 YAML string (a list of profile dicts, as in
            ``metadata.yaml``) or rosbags ``Qos`` objects; empty for none.

        Returns
        -------
        int
            Connection id for :meth:`write` / :meth:`write_message`.

        Raises
        ------
        BagError
            Unknown message type, malformed QoS, topic already added, or not open.
        """
        with self._lock:
            writer = self._require_open()
            if msgtype not in self._typestore.fielddefs:
                msg = f"{self._path}: unknown message type {msgtype!r} for topic {topic!r}"
                raise BagError(msg)
            qos = _parse_qos(qos_profiles, topic)
            if any(x.topic == topic and x.msgtype == msgtype for x in self._topics.values()):
                msg = f"{self._path}: cannot add topic {topic!r} ({msgtype}) twice"
                raise BagError(msg)
            try:
                digest = self._typestore.hash_rihs01(msgtype)
                schema_id = self._schemas.get(msgtype)
                if schema_id is None:
                    msgdef, _ = self._typestore.generate_msgdef(msgtype, ros_version=2)
                    encoding = "ros2idl" if msgdef.startswith(_IDL_MARK) else "ros2msg"
                    schema_id = writer.register_schema(msgtype, encoding, msgdef.encode())
                    self._schemas[msgtype] = schema_id
                offered = yaml.safe_dump(dump_qos_v9(qos), default_flow_style=False).strip()
                conn_id = writer.register_channel(
                    topic, "cdr", schema_id, {"offered_qos_profiles": offered}
                )
            except Exception as err:  # noqa: BLE001
                msg = f"{self._path}: cannot add topic {topic!r} ({one_line(err)})"
                raise BagError(msg) from None
            self._topics[conn_id] = _Topic(topic, msgtype, qos, digest)
            return conn_id

    def write(self, conn_id: int, timestamp_ns: int, data: bytes | bytearray | memoryview) -> None:
        """Write one message given as raw serialized CDR bytes, unchanged.

        Parameters
        ----------
        conn_id : int
            Id returned by :meth:`add_topic`.
        timestamp_ns : int
            Log time in nanoseconds (``0 <= t < 2**63``); also the publish time.
        data : bytes
            CDR bytes as delivered by an rclpy ``raw=True`` subscription.

        Raises
        ------
        BagError
            Unknown connection, bad timestamp or data type, or not open.
        """
        with self._lock:
            writer = self._require_open()
            item = self._topics.get(conn_id)
            if item is None:
                msg = f"{self._path}: unknown connection id {conn_id!r}"
                raise BagError(msg)
            try:
                stamp = operator.index(timestamp_ns)
            except TypeError:
                stamp = -1
            if not 0 <= stamp <= _MAX_TIMESTAMP:
                msg = f"{self._path}: invalid timestamp {timestamp_ns!r} on {item.topic!r}"
                raise BagError(msg)
            if not isinstance(data, (bytes, bytearray, memoryview)):
                msg = (
                    f"{self._path}: message data on {item.topic!r} must be bytes, "
                    f"got {type(data).__name__}"
                )
                raise BagError(msg)
            writer.add_message(conn_id, stamp, bytes(data), stamp)
            item.count += 1
            self._count += 1
            self._start = min(self._start, stamp)
            self._end = max(self._end, stamp)

    def write_message(self, conn_id: int, timestamp_ns: int, msg: object) -> None:
        """Serialize a rosbags message object to CDR with the typestore and write it.

        Parameters
        ----------
        conn_id : int
            Id returned by :meth:`add_topic`.
        timestamp_ns : int
            Log time in nanoseconds.
        msg : object
            Message instance from the typestore (``typestore.types[msgtype](...)``).

        Raises
        ------
        BagError
            Type mismatch with the topic, serialization failure, or as :meth:`write`.
        """
        with self._lock:
            self._require_open()
            item = self._topics.get(conn_id)
            if item is None:
                text = f"{self._path}: unknown connection id {conn_id!r}"
                raise BagError(text)
            have = getattr(msg, "__msgtype__", None)
            if have != item.msgtype:
                text = f"{self._path}: topic {item.topic!r} is {item.msgtype}, got {have!r}"
                raise BagError(text)
            try:
                data = self._typestore.serialize_cdr(msg, item.msgtype)
            except Exception as err:  # noqa: BLE001
                text = f"{self._path}: cannot serialize {item.msgtype} ({one_line(err)})"
                raise BagError(text) from None
            self.write(conn_id, timestamp_ns, data)

    def flush(self, fsync: bool = False) -> None:
        """Push buffered messages to the file so a crash cannot lose them.

        The mcap writer closes its pending chunk (if it holds messages, with its CRC and
        message indexes) and flushes the file. After ``flush()``,
        :func:`~ums_control.bag.salvage.recover_mcap` can salvage every message written
        so far even if the process is killed.

        Parameters
        ----------
        fsync : bool, optional
            Also ``os.fsync`` the file (survive power loss, not just a process kill).

        Notes
        -----
        A no-op unless the writer is open (a late timer after :meth:`close` is harmless).
        """
        with self._lock:
            if self._state != "open" or self._writer is None or self._file is None:
                return
            try:
                self._writer.flush()  # type: ignore[no-untyped-call]
                if fsync:
                    os.fsync(self._file.fileno())
            except Exception as err:  # noqa: BLE001
                msg = f"{self._path}: cannot flush bag ({one_line(err)})"
                raise BagError(msg) from None
