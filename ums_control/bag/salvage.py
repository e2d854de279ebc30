"""Salvaging the messages of a truncated or unfinished MCAP file (:func:`recover_mcap`).

A recorder killed with SIGKILL leaves an MCAP file with its flushed chunks but no
summary, no footer and no ``metadata.yaml``; a file may also be cut short. The file is
read sequentially with mcap's non-seeking stream reader until it ends or tears, and
every complete message is rewritten into a new, valid bag.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.records import Channel, DataEnd, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from .check import load_metadata
from .errors import BagError, one_line
from .mcap_check import MCAP_MAGIC
from .record import METADATA_NAME, parameters_from_record
from .writer import BagWriter

__all__ = ["recover_mcap"]


def _salvage_files(src: Path) -> list[Path]:
    if src.is_file():
        return [src]
    if not src.is_dir():
        msg = f"{src}: no such MCAP file or bag directory"
        raise BagError(msg)
    files: list[Path] = []
    with contextlib.suppress(BagError):
        names = load_metadata(src).get("relative_file_paths")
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
        out.tear = one_line(err)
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
            msg = f"{file}: cannot open MCAP file ({one_line(err)})"
            raise BagError(msg) from None
        if head != MCAP_MAGIC:
            msg = f"{file}: not an MCAP file (bad magic), nothing to recover"
            raise BagError(msg)
    parts = [_salvage(file) for file in files]

    record = next((p.record for p in parts if p.record is not None), None)
    params: dict[str, Any] = {}
    description = f"recovered from {src_path}"
    params_ok = False
    if record is not None:
        with contextlib.suppress(BagError):
            params = parameters_from_record(record, str(src_path))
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
