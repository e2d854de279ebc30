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

import contextlib
import operator
import os
import zlib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Final

import yaml
from mcap.records import Channel, Chunk, DataEnd, Footer, MessageIndex, Metadata, Statistics
from mcap.stream_reader import CRCValidationError, StreamReader, get_chunk_data_stream
from rosbags.highlevel import AnyReader

from .errors import BagError, one_line
from .record import (
    CUSTOM_DATA_PREFIX,
    METADATA_NAME,
    PARAMETERS_KEY,
    jazzy_typestore,
    parameters_from_record,
)

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

__all__ = [
    "BagCheck",
    "BagMessage",
    "check_bag",
    "load_metadata",
    "read_messages",
    "read_parameters",
    "ros_timestamp_ns",
    "topic_counts",
]

MCAP_MAGIC: Final = b"\x89MCAP0\r\n"
_FOOTER_LEN: Final = 1 + 8 + 20  # opcode, length, summary_start, summary_offset_start, crc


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


def load_metadata(bag: Path) -> dict[str, Any]:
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
        msg = f"{meta}: cannot parse metadata.yaml ({one_line(err)})"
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
        msg = f"{file}: cannot open MCAP file ({one_line(err)})"
        raise BagError(msg) from None
    if head != MCAP_MAGIC:
        msg = f"{file}: not an MCAP file (bad magic)" if size else f"{file}: MCAP file is empty"
        raise BagError(msg)
    if tail != MCAP_MAGIC:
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
        ``"chunks"``, ``"summary"`` (bags of :class:`~ums_control.bag.writer.BagWriter`
        carry all three). Empty for a file written without CRCs: damage inside a
        message then goes unnoticed unless it changes a count.
    record : dict[str, str]
        The ``ums_control`` MCAP metadata record (flat keys); empty if there is none.
    incomplete : tuple[str, ...]
        Why the bag holds less than its run, one phrase each (a bag salvaged by
        :func:`~ums_control.bag.salvage.recover_mcap` lost the tail of its run); empty for a
        complete bag.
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
            return parameters_from_record(self.record, str(self.path))
        custom = self.info.get("custom_data")
        if isinstance(custom, dict) and CUSTOM_DATA_PREFIX + PARAMETERS_KEY in custom:
            record = {
                key[len(CUSTOM_DATA_PREFIX) :]: str(value)
                for key, value in custom.items()
                if isinstance(key, str) and key.startswith(CUSTOM_DATA_PREFIX)
            }
            return parameters_from_record(record, str(self.path / "metadata.yaml"))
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
            msg = f"{file}: cannot open MCAP file ({one_line(err)})"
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
        footer_at = size - len(MCAP_MAGIC) - _FOOTER_LEN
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
        msg = f"{file}: damaged MCAP file ({one_line(err)})"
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
    info = load_metadata(bag)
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
        reader = AnyReader([bag], default_typestore=jazzy_typestore())
        reader.open()
    except Exception as err:  # noqa: BLE001
        msg = f"{bag}: cannot read bag ({one_line(err)})"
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
