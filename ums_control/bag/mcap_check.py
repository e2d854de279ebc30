"""One MCAP file verified: its magic at both ends and every CRC it carries, in one pass.

:func:`_verify_mcap` reads the file once with mcap's stream reader and returns what
:func:`~ums_control.bag.check.check_bag` compares: the channels, the summary statistics,
the message-index counts, the CRCs found and the ``ums_control`` metadata record.
"""

from __future__ import annotations

import os
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Final

from mcap.records import Channel, Chunk, DataEnd, Footer, MessageIndex, Metadata, Statistics
from mcap.stream_reader import CRCValidationError, StreamReader, get_chunk_data_stream

from .errors import BagError, one_line
from .record import METADATA_NAME

__all__ = ["MCAP_MAGIC"]

MCAP_MAGIC: Final = b"\x89MCAP0\r\n"
_FOOTER_LEN: Final = 1 + 8 + 20  # opcode, length, summary_start, summary_offset_start, crc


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
