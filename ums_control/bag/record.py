"""What a bag of ours carries besides its messages: the run's parameters.

The run's full parameter set travels inside the bag, twice:

* as an MCAP metadata record named :data:`METADATA_NAME` (``ums_control``) whose
  ``parameters_yaml`` key holds a ``yaml.safe_dump`` of the nested parameter dict,
  next to a few flat keys (format version, description, SHA-256 of the YAML, ...);
  :class:`~ums_control.bag.writer.BagWriter` puts it right after the MCAP header, so
  even a truncated file keeps it;
* in ``metadata.yaml`` ``custom_data`` (rosbag2 v9) under ``ums_control.*`` keys.

The message definitions come from rosbags' ROS 2 Jazzy typestore
(:func:`jazzy_typestore`).
"""

from __future__ import annotations

import functools
import hashlib
from collections.abc import Mapping
from pathlib import PurePath
from typing import TYPE_CHECKING, Any, Final

import yaml
from rosbags.typesys import Stores, get_typestore

from .errors import BagError, one_line

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

__all__ = [
    "CUSTOM_DATA_PREFIX",
    "FORMAT_VERSION",
    "METADATA_NAME",
    "PARAMETERS_KEY",
    "jazzy_typestore",
    "metadata_record",
    "parameters_from_record",
]

METADATA_NAME: Final = "ums_control"
"""Name of the MCAP metadata record holding the run's parameters."""
PARAMETERS_KEY: Final = "parameters_yaml"
"""Key of the YAML-dumped parameter dict in the metadata record."""
CUSTOM_DATA_PREFIX: Final = "ums_control."
"""Prefix of the same keys in ``metadata.yaml`` ``custom_data``."""
FORMAT_VERSION: Final = "1"


@functools.lru_cache(maxsize=1)
def jazzy_typestore() -> Typestore:
    """Shared, never mutated ROS 2 Jazzy typestore."""
    return get_typestore(Stores.ROS2_JAZZY)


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


def metadata_record(
    parameters: Mapping[str, Any], description: str, extra: Mapping[str, str]
) -> dict[str, str]:
    """Build the string→string ``ums_control`` metadata record."""
    params = _plain(dict(parameters), "parameters")
    text = yaml.safe_dump(params, sort_keys=False, allow_unicode=True, default_flow_style=False)
    record = {
        "format_version": FORMAT_VERSION,
        "writer": "ums_control.bag",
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


def parameters_from_record(record: Mapping[str, str], where: str) -> dict[str, Any]:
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
        msg = f"{where}: stored parameters are not valid YAML ({one_line(err)})"
        raise BagError(msg) from None
    if params is None:
        params = {}
    if not isinstance(params, dict):
        msg = f"{where}: stored parameters are a {type(params).__name__}, expected a mapping"
        raise BagError(msg)
    return params
