"""Verifying a rosbag2/MCAP bag: :func:`check_bag` and its result :class:`BagCheck`.

:func:`check_bag` loads ``metadata.yaml`` (:func:`load_metadata`), verifies every MCAP
file (:mod:`.mcap_check`: magic, every CRC) and requires that ``metadata.yaml``, the
MCAP summary statistics and the message indexes state the same message count per
topic; a damaged bag raises a one-line :class:`~ums_control.bag.errors.BagError`.
:mod:`.reader` then checks what it reads against these counts.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from rosbags.highlevel import AnyReader

from .errors import BagError, one_line
from .mcap_check import _check_magic, _verify_mcap
from .record import (
    CUSTOM_DATA_PREFIX,
    PARAMETERS_KEY,
    jazzy_typestore,
    parameters_from_record,
)

__all__ = ["BagCheck", "check_bag", "load_metadata"]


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
