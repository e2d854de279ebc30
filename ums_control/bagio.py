"""Rosbag2 (MCAP) bag writing, reading and salvage, without rclpy.

Bags follow SPEC §8: a rosbag2 directory holding ``metadata.yaml`` (format version 9)
and one MCAP file, profile ``ros2``, message encoding ``cdr``, schema encoding
``ros2msg``, message definitions from rosbags' ROS 2 Jazzy typestore.

The run's full parameter set travels inside the bag, twice:

* as an MCAP metadata record named :data:`METADATA_NAME` (``ums_control``) whose
  ``parameters_yaml`` key holds a ``yaml.safe_dump`` of the nested parameter dict,
  next to a few flat keys (format version, description, SHA-256 of the YAML, ...);
  the record sits right after the MCAP header, so even a truncated file keeps it;
* in ``metadata.yaml`` ``custom_data`` (rosbag2 v9) under ``ums_control.*`` keys.

rosbags' MCAP writer can only write its own ``rosbag2`` metadata record, so
:class:`BagWriter` writes the bag through :class:`rosbags.rosbag2.Writer`, puts the
``ums_control`` record into the data section right after the MCAP header itself
(through rosbags' storage file object), and on :meth:`BagWriter.close` replaces the
summary rosbags wrote by one that also indexes that record (metadata index,
statistics): the data section is untouched, only the few-kB summary is rewritten, so
closing stays fast for large bags. Should that not be possible (a rosbags version
without the file object), the finished file is instead rewritten record by record
with the ``mcap`` writer. Either way schemas, channels, messages (byte for byte), the
``rosbag2`` record and ``metadata.yaml`` are kept.

Integrity: rosbags stores every MCAP CRC as 0 ("not computed"), so closing also fills
in the CRC of each chunk and of the data section (one read of the file); the summary
CRC comes with the new summary. Every reader here first calls :func:`check_bag`: it
verifies each CRC the file carries (mcap's stream reader, ``validate_crcs=True``, plus
the summary CRC, which that reader skips) and that ``metadata.yaml``, the MCAP summary
statistics and the message indexes state the same message count per topic;
:func:`read_messages` then checks what it read against those counts. A damaged bag
thus raises a one-line :class:`BagError` instead of loading with wrong numbers; a
bag salvaged by :func:`recover_mcap` loads, marked ``incomplete``
(:attr:`BagCheck.incomplete`).

This module never imports rclpy: raw CDR bytes from ``raw=True`` subscriptions are
written as they are, and everything is read back with rosbags and mcap only.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import operator
import os
import struct
import threading
import zlib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path, PurePath
from typing import IO, TYPE_CHECKING, Any, Final

import yaml
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import (
    Attachment,
    Channel,
    Chunk,
    DataEnd,
    Footer,
    Header,
    Message,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.stream_reader import CRCValidationError, StreamReader, get_chunk_data_stream
from mcap.summary import Summary
from mcap.writer import CompressionType
from mcap.writer import Writer as McapFileWriter
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Qos
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

if TYPE_CHECKING:
    from types import TracebackType

    from rosbags.interfaces import Connection
    from rosbags.typesys.store import Typestore

__all__ = [
    "BagCheck",
    "BagError",
    "BagMessage",
    "BagWriter",
    "METADATA_NAME",
    "check_bag",
    "read_messages",
    "read_parameters",
    "recover_mcap",
    "ros_timestamp_ns",
    "topic_counts",
]

METADATA_NAME: Final = "ums_control"
"""Name of the MCAP metadata record holding the run's parameters."""
PARAMETERS_KEY: Final = "parameters_yaml"
"""Key of the YAML-dumped parameter dict in the metadata record."""
CUSTOM_DATA_PREFIX: Final = "ums_control."
"""Prefix of the same keys in ``metadata.yaml`` ``custom_data``."""
FORMAT_VERSION: Final = "1"

_MCAP_MAGIC: Final = b"\x89MCAP0\r\n"
_CHUNK_SIZE: Final = 1024 * 1024
_MAX_TIMESTAMP: Final = 2**63 - 1


class BagError(Exception):
    """A bag cannot be written, read or decoded; the message names the path and the fault."""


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


@functools.lru_cache(maxsize=1)
def _jazzy_typestore() -> Typestore:
    """Shared, never mutated ROS 2 Jazzy typestore."""
    return get_typestore(Stores.ROS2_JAZZY)


def _oneline(err: BaseException) -> str:
    """Exception as ``Type: message`` on one line."""
    text = " ".join(str(err).split()) or "(no details)"
    if len(text) > 300:
        text = text[:297] + "..."
    return f"{type(err).__name__}: {text}"


# --------------------------------------------------------------------------- parameters


def _plain(value: Any, where: str) -> Any:
    """Convert a parameter tree to YAML-safe builtins (numpy scalars/arrays via tolist)."""
    if value is None or type(value) in (bool, int, float, str):
        return value
    for kind in (bool, int, float, str):  # subclasses: numpy.float64, IntEnum, ...
        if isinstance(value, kind):
            return kind(value)
    if isinstance(value, Mapping):
        out: dict[str, Any] = {}
        for key, item in value.items():
            if not isinstance(key, str):
                msg = f"{where}: parameter keys must be str, got {key!r}"
                raise BagError(msg)
            out[key] = _plain(item, f"{where}.{key}")
        return out
    if isinstance(value, (list, tuple)):
        return [_plain(item, f"{where}[{i}]") for i, item in enumerate(value)]
    if isinstance(value, PurePath):
        return str(value)
    tolist = getattr(value, "tolist", None)  # numpy scalars and arrays
    if callable(tolist):
        return _plain(tolist(), where)
    msg = f"{where}: cannot store a {type(value).__name__} in the bag parameters"
    raise BagError(msg)


def _metadata_record(
    parameters: Mapping[str, Any], description: str, extra: Mapping[str, str]
) -> dict[str, str]:
    """Build the string→string ``ums_control`` metadata record."""
    params = _plain(dict(parameters), "parameters")
    text = yaml.safe_dump(params, sort_keys=False, allow_unicode=True, default_flow_style=False)
    record = {
        "format_version": FORMAT_VERSION,
        "writer": "ums_control.bagio",
        "ros_distro": "jazzy",
        "description": description,
        "sections": ",".join(params),
        "parameters_sha256": hashlib.sha256(text.encode()).hexdigest(),
        PARAMETERS_KEY: text,
    }
    for key, value in extra.items():
        if not isinstance(key, str) or not isinstance(value, str):
            msg = f"extra metadata must map str to str, got {key!r}: {value!r}"
            raise BagError(msg)
        if key in record:
            msg = f"extra metadata key {key!r} is reserved"
            raise BagError(msg)
        record[key] = value
    return record


def _parameters_from_record(record: Mapping[str, str], where: str) -> dict[str, Any]:
    """Parse and check the parameter dict of an ``ums_control`` record."""
    text = record.get(PARAMETERS_KEY)
    if text is None:
        msg = f"{where}: ums_control metadata has no {PARAMETERS_KEY!r} key"
        raise BagError(msg)
    digest = record.get("parameters_sha256")
    if digest and hashlib.sha256(text.encode()).hexdigest() != digest:
        msg = f"{where}: stored parameters do not match their SHA-256 (corrupt metadata)"
        raise BagError(msg)
    try:
        params = yaml.safe_load(text)
    except yaml.YAMLError as err:
        msg = f"{where}: stored parameters are not valid YAML ({_oneline(err)})"
        raise BagError(msg) from None
    if params is None:
        params = {}
    if not isinstance(params, dict):
        msg = f"{where}: stored parameters are a {type(params).__name__}, expected a mapping"
        raise BagError(msg)
    return params


def _encode_record(record: Metadata) -> bytes:
    """Serialize one MCAP record with the mcap library."""
    builder = RecordBuilder()
    record.write(builder)
    return bytes(builder.end())  # type: ignore[no-untyped-call]


# --------------------------------------------------------------------------- writing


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
        msg = f"topic {topic!r}: invalid offered QoS profiles ({_oneline(err)})"
        raise BagError(msg) from None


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
    so data recorded before an error is kept. Messages are buffered by rosbags in
    in-memory chunks of about 1 MiB; call :meth:`flush` periodically when a crash must
    not lose more than the last flush interval (see :func:`recover_mcap`). All methods
    are thread-safe.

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
        self._record = _metadata_record(parameters or {}, description, extra_metadata or {})
        self._typestore = typestore if typestore is not None else _jazzy_typestore()
        self._writer: Writer | None = None
        self._mcap_path: Path | None = None
        self._early: tuple[int, bytes] | None = None  # offset and bytes of the early record
        self._connections: dict[int, Connection] = {}
        self._count = 0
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

    # -- lifecycle -------------------------------------------------------------------

    def open(self) -> None:
        """Create the bag directory and start the MCAP file.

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
            writer = Writer(
                self._path, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP
            )
            for key, value in self._record.items():
                writer.set_custom_data(CUSTOM_DATA_PREFIX + key, value)
            try:
                writer.open()
            except Exception as err:  # noqa: BLE001
                msg = f"{self._path}: cannot create bag ({_oneline(err)})"
                raise BagError(msg) from None
            storage = writer.storage
            self._mcap_path = getattr(storage, "path", None)
            # Early copy of the parameters right after the MCAP header, so that a file
            # torn by a crash still carries them (rosbags exposes its file object as
            # ``storage.bio``; if a future version does not, close() still embeds them).
            bio = getattr(storage, "bio", None)
            if bio is not None and callable(getattr(bio, "write", None)):
                encoded = _encode_record(Metadata(name=METADATA_NAME, metadata=self._record))
                self._early = (bio.tell(), encoded)
                bio.write(encoded)
            self._writer = writer
            self._state = "open"

    def close(self) -> None:
        """Finalize the bag: MCAP summary and footer, ``metadata.yaml``, parameter record.

        Idempotent; a writer that was never opened just becomes closed.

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
            self._state = "closed"
            assert writer is not None
            try:
                writer.close()
            except Exception as err:  # noqa: BLE001
                msg = f"{self._path}: cannot finalize bag ({_oneline(err)})"
                raise BagError(msg) from None
            mcap_path = self._mcap_path or _mcap_files(self._path, _load_metadata(self._path))[0]
            if self._early is None or not _reindex_with_record(mcap_path, *self._early):
                _rewrite_with_record(mcap_path, self._record)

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
                add_note(f"BagWriter.close() also failed: {_oneline(err)}")

    def _require_open(self) -> Writer:
        if self._state != "open" or self._writer is None:
            msg = f"{self._path}: BagWriter is {self._state}, not open"
            raise BagError(msg)
        return self._writer

    # -- topics and messages ---------------------------------------------------------

    def add_topic(self, topic: str, msgtype: str, qos_profiles: str | Sequence[Qos] = "") -> int:
        """Register a topic (one rosbag2 connection / MCAP channel).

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
            try:
                conn = writer.add_connection(
                    topic,
                    msgtype,
                    typestore=self._typestore,
                    serialization_format="cdr",
                    offered_qos_profiles=qos,
                )
            except Exception as err:  # noqa: BLE001
                msg = f"{self._path}: cannot add topic {topic!r} ({_oneline(err)})"
                raise BagError(msg) from None
            self._connections[conn.id] = conn
            return conn.id

    def write(self, conn_id: int, timestamp_ns: int, data: bytes | bytearray | memoryview) -> None:
        """Write one message given as raw serialized CDR bytes, unchanged.

        Parameters
        ----------
        conn_id : int
            Id returned by :meth:`add_topic`.
        timestamp_ns : int
            Log time in nanoseconds (``0 <= t < 2**63``).
        data : bytes
            CDR bytes as delivered by an rclpy ``raw=True`` subscription.

        Raises
        ------
        BagError
            Unknown connection, bad timestamp or data type, or not open.
        """
        with self._lock:
            writer = self._require_open()
            conn = self._connections.get(conn_id)
            if conn is None:
                msg = f"{self._path}: unknown connection id {conn_id!r}"
                raise BagError(msg)
            try:
                stamp = operator.index(timestamp_ns)
            except TypeError:
                stamp = -1
            if not 0 <= stamp <= _MAX_TIMESTAMP:
                msg = f"{self._path}: invalid timestamp {timestamp_ns!r} on {conn.topic!r}"
                raise BagError(msg)
            if not isinstance(data, (bytes, bytearray, memoryview)):
                msg = (
                    f"{self._path}: message data on {conn.topic!r} must be bytes, "
                    f"got {type(data).__name__}"
                )
                raise BagError(msg)
            writer.write(conn, stamp, bytes(data) if isinstance(data, bytearray) else data)
            self._count += 1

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
            conn = self._connections.get(conn_id)
            if conn is None:
                text = f"{self._path}: unknown connection id {conn_id!r}"
                raise BagError(text)
            have = getattr(msg, "__msgtype__", None)
            if have != conn.msgtype:
                text = f"{self._path}: topic {conn.topic!r} is {conn.msgtype}, got {have!r}"
                raise BagError(text)
            try:
                data = self._typestore.serialize_cdr(msg, conn.msgtype)
            except Exception as err:  # noqa: BLE001
                text = f"{self._path}: cannot serialize {conn.msgtype} ({_oneline(err)})"
                raise BagError(text) from None
            self.write(conn_id, timestamp_ns, data)

    def flush(self, fsync: bool = False) -> None:
        """Push buffered messages to the file so a crash cannot lose them.

        Closes rosbags' pending in-memory MCAP chunk (if it holds messages) and flushes
        the file. After ``flush()``, :func:`recover_mcap` can salvage every message
        written so far even if the process is killed.

        Parameters
        ----------
        fsync : bool, optional
            Also ``os.fsync`` the file (survive power loss, not just a process kill).

        Notes
        -----
        A no-op unless the writer is open (a late timer after :meth:`close` is harmless).
        Relies on rosbags' MCAP storage internals (``close_chunk``, ``chunk``, ``bio``);
        with a rosbags version lacking them it only flushes what it can.
        """
        with self._lock:
            if self._state != "open" or self._writer is None:
                return
            storage = self._writer.storage
            chunk = getattr(storage, "chunk", None)
            close_chunk = getattr(storage, "close_chunk", None)
            start = getattr(chunk, "message_start_time", None)
            end = getattr(chunk, "message_end_time", None)
            if callable(close_chunk) and isinstance(start, int) and isinstance(end, int):
                if start <= end:  # the pending chunk holds at least one message
                    close_chunk()
            bio = getattr(storage, "bio", None)
            if bio is not None:
                bio.flush()
                if fsync:
                    os.fsync(bio.fileno())


_FOOTER_LEN: Final = 1 + 8 + 20  # opcode, length, summary_start, summary_offset_start, crc
_DATA_END_LEN: Final = 1 + 8 + 4  # opcode, length, data_section_crc


def _reindex_with_record(mcap_path: Path, offset: int, encoded: bytes) -> bool:
    """Replace the summary of a finished MCAP file by one that indexes our early record.

    The data section (which already holds the record at ``offset``) is left as it is;
    DataEnd, summary, summary offsets and footer are written anew (layout as the mcap
    writer's ``finish``), with the record in the metadata index and the statistics'
    metadata count. Returns False, leaving the file as it was, if the file is not laid
    out as expected or the result does not read back; the caller then rewrites it.
    """
    try:
        with mcap_path.open("r+b") as fh:
            size = fh.seek(0, os.SEEK_END)
            fh.seek(size - _FOOTER_LEN - len(_MCAP_MAGIC))
            footer = fh.read(_FOOTER_LEN + len(_MCAP_MAGIC))
            opcode, length, summary_start, _, _ = struct.unpack_from("<BQQQI", footer)
            if opcode != Opcode.FOOTER or length != 20 or footer[-8:] != _MCAP_MAGIC:
                return False
            data_end = summary_start - _DATA_END_LEN
            if summary_start == 0 or data_end <= offset:
                return False
            fh.seek(data_end)
            old_tail = fh.read()
            opcode, length, data_crc = struct.unpack_from("<BQI", old_tail)
            if opcode != Opcode.DATA_END or length != 4:
                return False
            fh.seek(offset)
            if fh.read(len(encoded)) != encoded:
                return False
            fh.seek(0)
            summary = make_reader(fh).get_summary()
            if summary is None or summary.statistics is None:
                return False
            if any(x.name == METADATA_NAME for x in summary.metadata_indexes):
                return False
            if data_crc == 0:
                data_crc = _fill_data_crcs(fh, summary, data_end)
            tail = _summary_tail(summary, data_end, data_crc, offset, len(encoded))
            try:
                fh.seek(data_end)
                fh.write(tail)
                fh.truncate()
                fh.flush()
                fh.seek(0)
                reader = make_reader(fh)
                names = [x.name for x in reader.iter_metadata()]
                if names.count(METADATA_NAME) != 1:
                    msg = "re-indexed file does not read back"
                    raise BagError(msg)
                _verify_mcap(mcap_path, fh)  # every CRC just written reads back
            except Exception:
                fh.seek(data_end)
                fh.write(old_tail)
                fh.truncate()
                fh.flush()
                raise
            os.fsync(fh.fileno())
    except Exception:  # noqa: BLE001 - the full rewrite is the fallback
        return False
    return True


_CHUNK_HEAD: Final = struct.Struct("<BQQQQII")
"""Chunk record up to its compression string: opcode, length, message start and end
time, uncompressed size, uncompressed CRC, length of the compression name."""


def _fill_data_crcs(fh: IO[bytes], summary: Summary, data_end: int) -> int:
    """Write the CRCs rosbags leaves at 0 (MCAP: "not computed") into a finished file.

    Every uncompressed chunk without a CRC gets the CRC-32 of its records (patched in
    place, 4 bytes); returns the CRC-32 of the data section (magic included, up to the
    DataEnd record), for DataEnd. With these, every byte of the file before the summary
    is covered by a CRC the reader checks (:func:`check_bag`); the summary has its own.
    """
    for index in sorted(summary.chunk_indexes, key=lambda x: x.chunk_start_offset):
        start = index.chunk_start_offset
        fh.seek(start)
        head = fh.read(_CHUNK_HEAD.size)
        if len(head) != _CHUNK_HEAD.size:
            msg = f"chunk at offset {start} is cut short"
            raise BagError(msg)
        opcode, _, _, _, size, crc, name_len = _CHUNK_HEAD.unpack(head)
        if opcode != Opcode.CHUNK:
            msg = f"no chunk at offset {start}"
            raise BagError(msg)
        if crc or name_len:  # already has a CRC, or compressed (DataEnd's CRC covers it)
            continue
        (length,) = struct.unpack("<Q", fh.read(8))
        records = fh.read(length)
        if length != size or len(records) != size:
            msg = f"chunk at offset {start}: {len(records)} bytes of records, expected {size}"
            raise BagError(msg)
        fh.seek(start + _CHUNK_HEAD.size - 8)  # the uncompressed_crc field
        fh.write(struct.pack("<I", zlib.crc32(records)))
    fh.flush()
    fh.seek(0)
    crc = 0
    left = data_end
    while left > 0:
        block = fh.read(min(left, _CHUNK_SIZE))
        if not block:
            msg = f"data section ends at {data_end - left}, expected {data_end}"
            raise BagError(msg)
        crc = zlib.crc32(block, crc)
        left -= len(block)
    return crc


def _summary_tail(
    summary: Summary, data_end: int, data_crc: int, offset: int, length: int
) -> bytes:
    """DataEnd + summary + summary offsets + footer + magic, starting at ``data_end``."""
    assert summary.statistics is not None
    head = RecordBuilder()
    DataEnd(data_section_crc=data_crc).write(head)
    start = data_end + head.count
    body = RecordBuilder()
    offsets: list[SummaryOffset] = []

    def group(opcode: Opcode, records: Sequence[Any]) -> None:
        begin = body.count
        for item in records:
            item.write(body)
        if body.count > begin:
            offsets.append(SummaryOffset(opcode, start + begin, body.count - begin))

    metadata_indexes = sorted(
        [*summary.metadata_indexes, MetadataIndex(offset, length, METADATA_NAME)],
        key=lambda x: x.offset,
    )
    stats = dataclasses.replace(
        summary.statistics, metadata_count=summary.statistics.metadata_count + 1
    )
    group(Opcode.SCHEMA, list(summary.schemas.values()))
    group(Opcode.CHANNEL, list(summary.channels.values()))
    group(Opcode.STATISTICS, [stats])
    group(Opcode.CHUNK_INDEX, summary.chunk_indexes)
    group(Opcode.ATTACHMENT_INDEX, summary.attachment_indexes)
    group(Opcode.METADATA_INDEX, metadata_indexes)
    offset_start = start + body.count
    for item in offsets:
        item.write(body)
    data = bytes(body.end())  # type: ignore[no-untyped-call]
    crc = zlib.crc32(data)
    crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, start, offset_start), crc)
    Footer(summary_start=start, summary_offset_start=offset_start, summary_crc=crc).write(head)
    footer = bytes(head.end())  # type: ignore[no-untyped-call]
    return footer[:_DATA_END_LEN] + data + footer[_DATA_END_LEN:] + _MCAP_MAGIC


def _rewrite_with_record(mcap_path: Path, record: Mapping[str, str]) -> None:
    """Rewrite a finished MCAP file with ``record`` first and a complete summary.

    Every schema, channel, message (same bytes, log/publish time, sequence), attachment
    and metadata record of the data section is kept; an older ``ums_control`` record is
    replaced. Written to a temporary file and atomically renamed over the original.
    """
    tmp = mcap_path.with_name(mcap_path.name + ".tmp")
    try:
        with mcap_path.open("rb") as src, tmp.open("wb") as dst:
            _copy_mcap(src, dst, record)
            dst.flush()
            os.fsync(dst.fileno())
        tmp.replace(mcap_path)
    except Exception as err:  # noqa: BLE001
        with contextlib.suppress(OSError):
            tmp.unlink()
        msg = f"{mcap_path}: cannot embed the parameter record ({_oneline(err)})"
        raise BagError(msg) from None


def _copy_mcap(src: IO[bytes], dst: IO[bytes], record: Mapping[str, str]) -> None:
    out: McapFileWriter | None = None
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    for rec in StreamReader(src, validate_crcs=True).records:
        if isinstance(rec, Header):
            out = McapFileWriter(
                dst,
                chunk_size=_CHUNK_SIZE,
                compression=CompressionType.NONE,
                enable_crcs=True,
                enable_data_crcs=True,
            )
            library = f"{rec.library}; ums_control.bagio" if rec.library else "ums_control.bagio"
            out.start(profile=rec.profile, library=library)
            out.add_metadata(METADATA_NAME, dict(record))
            continue
        if out is None:
            msg = "MCAP file does not start with a header record"
            raise BagError(msg)
        if isinstance(rec, Schema):
            if rec.id not in schemas:
                schemas[rec.id] = out.register_schema(rec.name, rec.encoding, rec.data)
        elif isinstance(rec, Channel):
            if rec.id not in channels:
                schema_id = schemas[rec.schema_id] if rec.schema_id else 0
                channels[rec.id] = out.register_channel(
                    rec.topic, rec.message_encoding, schema_id, dict(rec.metadata)
                )
        elif isinstance(rec, Message):
            out.add_message(
                channels[rec.channel_id], rec.log_time, rec.data, rec.publish_time, rec.sequence
            )
        elif isinstance(rec, Metadata):
            if rec.name != METADATA_NAME:
                out.add_metadata(rec.name, dict(rec.metadata))
        elif isinstance(rec, Attachment):
            out.add_attachment(rec.create_time, rec.log_time, rec.name, rec.media_type, rec.data)
        elif isinstance(rec, (DataEnd, Footer)):
            break
    if out is None:
        msg = "MCAP file has no header record"
        raise BagError(msg)
    out.finish()  # type: ignore[no-untyped-call]


# --------------------------------------------------------------------------- reading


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
        store = self.typestore if self.typestore is not None else _jazzy_typestore()
        try:
            message = store.deserialize_cdr(self.rawdata, self.msgtype)
        except Exception as err:  # noqa: BLE001
            message = None if strict else _deserialize_lenient(store, self.rawdata, self.msgtype)
            if message is None:
                text = (
                    f"cannot decode {self.msgtype} on {self.topic!r} at "
                    f"t={self.timestamp_ns} ns ({_oneline(err)})"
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


def _load_metadata(bag: Path) -> dict[str, Any]:
    """Check a bag directory and return its ``rosbag2_bagfile_information``."""
    if not bag.exists():
        msg = f"{bag}: no such bag directory"
        raise BagError(msg)
    if not bag.is_dir():
        msg = f"{bag}: not a directory (a rosbag2 bag is a directory with metadata.yaml)"
        raise BagError(msg)
    meta = bag / "metadata.yaml"
    if not meta.is_file():
        msg = (
            f"{bag}: metadata.yaml is missing (not a bag, or its recorder did not finish; "
            "try recover_mcap)"
        )
        raise BagError(msg)
    try:
        doc = yaml.safe_load(meta.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:
        msg = f"{meta}: cannot parse metadata.yaml ({_oneline(err)})"
        raise BagError(msg) from None
    info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        msg = f"{meta}: invalid metadata.yaml (no rosbag2_bagfile_information mapping)"
        raise BagError(msg)
    storage = info.get("storage_identifier")
    if storage != "mcap":
        msg = f"{meta}: storage_identifier is {storage!r}, expected 'mcap'"
        raise BagError(msg)
    return info


def _mcap_files(bag: Path, info: Mapping[str, Any]) -> list[Path]:
    """The bag's MCAP files, each checked for MCAP magic at both ends."""
    names = info.get("relative_file_paths")
    if not isinstance(names, list) or not names or not all(isinstance(x, str) for x in names):
        msg = f"{bag / 'metadata.yaml'}: invalid relative_file_paths {names!r}"
        raise BagError(msg)
    files = [bag / name for name in names]
    for file in files:
        _check_magic(file)
    return files


def _check_magic(file: Path) -> None:
    try:
        with file.open("rb") as fh:
            head = fh.read(8)
            size = fh.seek(0, os.SEEK_END)
            tail = b""
            if size >= 16:
                fh.seek(-8, os.SEEK_END)
                tail = fh.read(8)
    except OSError as err:
        msg = f"{file}: cannot open MCAP file ({_oneline(err)})"
        raise BagError(msg) from None
    if head != _MCAP_MAGIC:
        msg = f"{file}: not an MCAP file (bad magic)" if size else f"{file}: MCAP file is empty"
        raise BagError(msg)
    if tail != _MCAP_MAGIC:
        msg = (
            f"{file}: MCAP file is truncated or was not closed (no footer); "
            "salvage it with recover_mcap()"
        )
        raise BagError(msg)


@dataclass(frozen=True)
class BagCheck:
    """A bag whose MCAP CRCs and message counts were verified by :func:`check_bag`.

    Attributes
    ----------
    path : Path
        Bag directory.
    counts : dict[str, int]
        Messages per topic (topics without messages included, with 0). Every count
        the bag states agrees: ``metadata.yaml``, the MCAP summary statistics and the
        MCAP message indexes; :func:`read_messages` checks what it reads against it.
    crcs : tuple[str, ...]
        The CRCs the MCAP file carries, every one verified: ``"data section"``,
        ``"chunks"``, ``"summary"`` (bags of :class:`BagWriter` carry all three). Empty
        for a file written without CRCs: damage inside a message then goes unnoticed
        unless it changes a count.
    record : dict[str, str]
        The ``ums_control`` MCAP metadata record (flat keys); empty if there is none.
    incomplete : tuple[str, ...]
        Why the bag holds less than its run, one phrase each (a bag salvaged by
        :func:`recover_mcap` lost the tail of its run); empty for a complete bag.
    """

    path: Path
    counts: dict[str, int]
    crcs: tuple[str, ...]
    record: dict[str, str] = field(repr=False)
    info: dict[str, Any] = field(repr=False)
    """``metadata.yaml``'s ``rosbag2_bagfile_information``."""
    incomplete: tuple[str, ...] = ()

    def parameters(self) -> dict[str, Any]:
        """The run's parameter dict (:func:`read_parameters`).

        Raises
        ------
        BagError
            No parameters stored, or stored parameters that do not check out.
        """
        if self.record:
            return _parameters_from_record(self.record, str(self.path))
        custom = self.info.get("custom_data")
        if isinstance(custom, dict) and CUSTOM_DATA_PREFIX + PARAMETERS_KEY in custom:
            record = {
                key[len(CUSTOM_DATA_PREFIX) :]: str(value)
                for key, value in custom.items()
                if isinstance(key, str) and key.startswith(CUSTOM_DATA_PREFIX)
            }
            return _parameters_from_record(record, str(self.path / "metadata.yaml"))
        msg = f"{self.path}: no ums_control parameters stored in this bag"
        raise BagError(msg)


@dataclass
class _McapFacts:
    """What one pass over an MCAP file found (:func:`_verify_mcap`)."""

    topics: dict[int, str] = field(default_factory=dict)
    """Channel id to topic (summary channels first, then the data section's)."""
    statistics: dict[int, int] | None = None
    """Messages per channel id from the summary's Statistics record."""
    indexed: dict[int, int] = field(default_factory=dict)
    """Messages per channel id summed over the MessageIndex records."""
    has_indexes: bool = False
    crcs: set[str] = field(default_factory=set)
    record: dict[str, str] | None = None


def _verify_mcap(file: Path, fh: IO[bytes] | None = None) -> _McapFacts:
    """Read an MCAP file once, verifying every CRC it carries; raise BagError on damage.

    mcap's :class:`~mcap.stream_reader.StreamReader` with ``validate_crcs=True``
    checks the data-section CRC (in DataEnd: magic, header and every record up to
    DataEnd); each chunk's CRC is checked with mcap's ``get_chunk_data_stream``; the
    summary CRC (in the footer: summary section and footer fields), which the mcap
    reader does not check, is computed here with zlib. A CRC of 0 means "not stored"
    (MCAP spec) and is skipped. Chunks are not broken up (fast: about 0.2 s for an
    18 MB bag), so messages are counted from the message indexes.
    """
    if fh is None:
        try:
            with file.open("rb") as own:
                return _verify_mcap(file, own)
        except OSError as err:
            msg = f"{file}: cannot open MCAP file ({_oneline(err)})"
            raise BagError(msg) from None
    facts = _McapFacts()
    data_topics: dict[int, str] = {}
    summary_start = -1
    footer: Footer | None = None
    where = "data section"
    try:
        size = fh.seek(0, os.SEEK_END)
        fh.seek(0)
        reader = StreamReader(fh, validate_crcs=True, emit_chunks=True, record_size_limit=size)
        for rec in reader.records:
            if isinstance(rec, Chunk):
                where = "chunk"
                get_chunk_data_stream(rec, validate_crc=True)
                where = "data section"
                if rec.uncompressed_crc:
                    facts.crcs.add("chunks")
            elif isinstance(rec, MessageIndex):
                facts.has_indexes = True
                facts.indexed[rec.channel_id] = facts.indexed.get(rec.channel_id, 0) + len(
                    rec.records
                )
            elif isinstance(rec, Channel):
                if summary_start < 0:
                    data_topics.setdefault(rec.id, rec.topic)
                else:
                    facts.topics.setdefault(rec.id, rec.topic)
            elif isinstance(rec, Statistics):
                facts.statistics = dict(rec.channel_message_counts)
            elif isinstance(rec, Metadata) and rec.name == METADATA_NAME and summary_start < 0:
                facts.record = dict(rec.metadata)
            elif isinstance(rec, DataEnd):
                if summary_start >= 0:
                    msg = "a second DataEnd record"
                    raise BagError(msg)
                if rec.data_section_crc:
                    facts.crcs.add("data section")
                summary_start = fh.tell()
                where = "summary"
            elif isinstance(rec, Footer):
                footer = rec
        if footer is None or summary_start < 0:
            msg = "no DataEnd or Footer record"
            raise BagError(msg)
        footer_at = size - len(_MCAP_MAGIC) - _FOOTER_LEN
        if footer.summary_start not in (0, summary_start):
            msg = (
                f"the footer puts the summary at {footer.summary_start}, "
                f"the data section ends at {summary_start}"
            )
            raise BagError(msg)
        if footer.summary_crc:
            start = footer.summary_start or footer_at
            fh.seek(start)
            covered = fh.read(footer_at + _FOOTER_LEN - 4 - start)  # up to the CRC field
            if zlib.crc32(covered) != footer.summary_crc:
                where = "summary"
                raise CRCValidationError(footer.summary_crc, zlib.crc32(covered), footer)
            facts.crcs.add("summary")
    except CRCValidationError:
        msg = f"{file}: CRC mismatch in the {where} (the file is damaged)"
        raise BagError(msg) from None
    except Exception as err:  # noqa: BLE001 - any parse failure of a damaged file
        msg = f"{file}: damaged MCAP file ({_oneline(err)})"
        raise BagError(msg) from None
    for cid, topic in data_topics.items():
        facts.topics.setdefault(cid, topic)
    return facts


def _metadata_counts(bag: Path, info: Mapping[str, Any]) -> dict[str, int]:
    """Messages per topic as ``metadata.yaml`` states them."""
    items = info.get("topics_with_message_count")
    if not isinstance(items, list):
        msg = f"{bag / 'metadata.yaml'}: invalid topics_with_message_count {items!r}"
        raise BagError(msg)
    counts: dict[str, int] = {}
    for item in items:
        meta = item.get("topic_metadata") if isinstance(item, dict) else None
        name = meta.get("name") if isinstance(meta, dict) else None
        count = item.get("message_count") if isinstance(item, dict) else None
        if not isinstance(name, str) or type(count) is not int or count < 0:
            msg = f"{bag / 'metadata.yaml'}: invalid topics_with_message_count entry {item!r}"
            raise BagError(msg)
        counts[name] = counts.get(name, 0) + count
    total = info.get("message_count")
    if total is not None and total != sum(counts.values()):
        msg = (
            f"{bag / 'metadata.yaml'}: message_count {total!r} is not the sum of the "
            f"topics' counts ({sum(counts.values())}): damaged metadata"
        )
        raise BagError(msg)
    return counts


def _by_topic(per_channel: Mapping[int, int], topics: Mapping[int, str]) -> dict[str, int]:
    out: dict[str, int] = {}
    for cid, count in per_channel.items():
        name = topics.get(cid, f"<unknown channel {cid}>")
        out[name] = out.get(name, 0) + count
    return out


def _compare_counts(bag: Path, sources: Mapping[str, Mapping[str, int]]) -> dict[str, int]:
    """Per-topic counts on which every source agrees (absent topic = 0), else BagError."""
    names = sorted({t for counts in sources.values() for t in counts})
    first, *others = sources
    for topic in names:
        want = sources[first].get(topic, 0)
        for other in others:
            have = sources[other].get(topic, 0)
            if have != want:
                msg = (
                    f"{bag}: {topic}: {first} counts {want} messages, {other} {have} "
                    "(damaged or mismatched bag)"
                )
                raise BagError(msg)
    return {t: sources[first].get(t, 0) for t in names}


def _incomplete_reasons(record: Mapping[str, str]) -> tuple[str, ...]:
    src = record.get("recovered_from")
    if not src:
        return ()
    tear = record.get("recovery_tear", "none")
    if tear and tear != "none":
        return (f"salvaged by recover_mcap from {src}, torn at: {tear}",)
    return (f"salvaged by recover_mcap from {src}; what was not flushed is lost",)


def check_bag(path: Path | str) -> BagCheck:
    """Verify a bag: MCAP structure and CRCs, and every message count it states.

    One pass over each MCAP file (:func:`_verify_mcap`): every CRC the file carries
    must match (data section, chunks, summary); the message counts of ``metadata.yaml``,
    the MCAP summary statistics and the message indexes must agree per topic. What is
    then read is checked against these counts by :func:`read_messages`.

    Parameters
    ----------
    path : Path or str
        Bag directory.

    Returns
    -------
    BagCheck
        The verified counts, the CRCs found, the ``ums_control`` record and whether the
        bag is incomplete (:attr:`BagCheck.incomplete`).

    Raises
    ------
    BagError
        Missing, invalid or damaged bag (one line naming the file and the fault).
    """
    bag = Path(path)
    info = _load_metadata(bag)
    files = _mcap_files(bag, info)
    facts = [_verify_mcap(file) for file in files]
    sources: dict[str, dict[str, int]] = {"metadata.yaml": _metadata_counts(bag, info)}
    if all(f.statistics is not None for f in facts):
        stats: dict[str, int] = {}
        for f in facts:
            for topic, n in _by_topic(f.statistics or {}, f.topics).items():
                stats[topic] = stats.get(topic, 0) + n
        sources["the MCAP summary"] = stats
    if all(f.has_indexes for f in facts):
        indexed: dict[str, int] = {}
        for f in facts:
            for topic, n in _by_topic(f.indexed, f.topics).items():
                indexed[topic] = indexed.get(topic, 0) + n
        sources["the MCAP message indexes"] = indexed
    counts = _compare_counts(bag, sources)
    with _any_reader(bag) as reader:  # rosbags must be able to open it too
        for topic in reader.topics:
            counts.setdefault(topic, 0)
    record = next((f.record for f in facts if f.record is not None), None) or {}
    crcs = tuple(
        x for x in ("data section", "chunks", "summary") if all(x in f.crcs for f in facts)
    )
    return BagCheck(bag, counts, crcs, record, info, _incomplete_reasons(record))


@contextlib.contextmanager
def _any_reader(bag: Path) -> Iterator[AnyReader]:
    """Open ``bag`` with AnyReader; every rosbags failure becomes a one-line BagError."""
    try:
        reader = AnyReader([bag], default_typestore=_jazzy_typestore())
        reader.open()
    except Exception as err:  # noqa: BLE001
        msg = f"{bag}: cannot read bag ({_oneline(err)})"
        raise BagError(msg) from None
    try:
        yield reader
    finally:
        with contextlib.suppress(Exception):
            reader.close()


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
            msg = f"{bag}: corrupt bag data ({_oneline(err)})"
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
        The nested parameter dict given to :class:`BagWriter`.

    Raises
    ------
    BagError
        Missing, invalid or damaged bag, or no parameters stored.
    """
    return check_bag(path).parameters()


# --------------------------------------------------------------------------- recovery


def _salvage_files(src: Path) -> list[Path]:
    if src.is_file():
        return [src]
    if not src.is_dir():
        msg = f"{src}: no such MCAP file or bag directory"
        raise BagError(msg)
    files: list[Path] = []
    with contextlib.suppress(BagError):
        names = _load_metadata(src).get("relative_file_paths")
        if isinstance(names, list):
            files = [src / x for x in names if isinstance(x, str) and (src / x).is_file()]
    if not files:
        files = sorted(src.glob("*.mcap"))
    if not files:
        msg = f"{src}: no MCAP file to recover"
        raise BagError(msg)
    return files


@dataclass
class _Salvage:
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    record: dict[str, str] | None = None
    tear: str = ""


def _salvage(file: Path) -> _Salvage:
    """Stream-read ``file`` until it ends or tears; keep every complete record."""
    out = _Salvage()
    try:
        size = file.stat().st_size
        with file.open("rb") as fh:
            reader = StreamReader(fh, validate_crcs=True, record_size_limit=size)
            for rec in reader.records:
                if isinstance(rec, Schema):
                    out.schemas.setdefault(rec.id, rec)
                elif isinstance(rec, Channel):
                    out.channels.setdefault(rec.id, rec)
                elif isinstance(rec, Message):
                    out.messages.append(rec)
                elif isinstance(rec, Metadata) and rec.name == METADATA_NAME:
                    out.record = dict(rec.metadata)
                elif isinstance(rec, (DataEnd, Footer)):
                    break
    except Exception as err:  # noqa: BLE001 - the tear: keep what was read before it
        out.tear = _oneline(err)
    return out


def recover_mcap(src: Path | str, dst: Path | str) -> int:
    """Salvage the readable messages of a truncated or unfinished MCAP file.

    For a recorder killed with SIGKILL (no summary, no footer, maybe no
    ``metadata.yaml``) or a file cut short: the file is read sequentially with mcap's
    non-seeking stream reader, which stops at the tear; every complete message whose
    channel and schema were read is rewritten with :class:`BagWriter` into a new,
    valid bag. The ``ums_control`` parameter record is copied when it was readable.

    Parameters
    ----------
    src : Path or str
        A bag directory or an ``.mcap`` file.
    dst : Path or str
        New bag directory to create; must not exist.

    Returns
    -------
    int
        Number of messages recovered (0 if the tear precedes all of them).

    Raises
    ------
    BagError
        ``src`` missing or not MCAP at all, or ``dst`` cannot be written.
    """
    src_path = Path(src)
    files = _salvage_files(src_path)
    for file in files:
        try:
            with file.open("rb") as fh:
                head = fh.read(8)
        except OSError as err:
            msg = f"{file}: cannot open MCAP file ({_oneline(err)})"
            raise BagError(msg) from None
        if head != _MCAP_MAGIC:
            msg = f"{file}: not an MCAP file (bad magic), nothing to recover"
            raise BagError(msg)
    parts = [_salvage(file) for file in files]

    record = next((p.record for p in parts if p.record is not None), None)
    params: dict[str, Any] = {}
    description = f"recovered from {src_path}"
    params_ok = False
    if record is not None:
        with contextlib.suppress(BagError):
            params = _parameters_from_record(record, str(src_path))
            params_ok = True
        description = record.get("description", "") or description
    extra = {
        "recovered_from": str(src_path),
        "recovery_tear": "; ".join(p.tear for p in parts if p.tear) or "none",
        "parameters_recovered": "true" if params_ok else "false",
    }

    store = get_typestore(Stores.ROS2_JAZZY)  # private copy: may gain the bag's own types
    for part in parts:
        for schema in part.schemas.values():
            if schema.encoding != "ros2msg" or schema.name in store.fielddefs:
                continue
            with contextlib.suppress(Exception):
                store.register(get_types_from_msg(schema.data.decode(), schema.name))

    count = 0
    with BagWriter(
        Path(dst), params, description, typestore=store, extra_metadata=extra
    ) as writer:
        conn_ids: dict[tuple[str, str], int] = {}
        for part in parts:
            channel_conn: dict[int, int] = {}
            for cid, channel in part.channels.items():
                chan_schema = part.schemas.get(channel.schema_id)
                if chan_schema is None or chan_schema.name not in store.fielddefs:
                    continue
                msgtype = chan_schema.name
                key = (channel.topic, msgtype)
                if key not in conn_ids:
                    qos = channel.metadata.get("offered_qos_profiles", "")
                    try:
                        conn_ids[key] = writer.add_topic(channel.topic, msgtype, qos)
                    except BagError:
                        conn_ids[key] = writer.add_topic(channel.topic, msgtype)
                channel_conn[cid] = conn_ids[key]
            for message in part.messages:
                conn_id = channel_conn.get(message.channel_id)
                if conn_id is not None:
                    writer.write(conn_id, message.log_time, message.data)
                    count += 1
    return count
