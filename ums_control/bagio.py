"""Moved to :mod:`ums_control.bag` (see CHANGELOG.md); kept for the paths documented before.

``from ums_control.bagio import read_parameters, recover_mcap, BagWriter, ...`` keeps
working; new code imports :mod:`ums_control.bag`.
"""

from .bag import (
    METADATA_NAME,
    BagCheck,
    BagError,
    BagMessage,
    BagWriter,
    check_bag,
    read_messages,
    read_parameters,
    recover_mcap,
    ros_timestamp_ns,
    topic_counts,
)

__all__ = [
    "METADATA_NAME",
    "BagCheck",
    "BagError",
    "BagMessage",
    "BagWriter",
    "check_bag",
    "read_messages",
    "read_parameters",
    "recover_mcap",
    "ros_timestamp_ns",
    "topic_counts",
]
