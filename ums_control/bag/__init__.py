"""``bag/``: rosbag2/MCAP bags of a run — writing, reading, salvage, signal extraction.

* :mod:`.writer` — :class:`BagWriter`, through the ``mcap`` library's own writer;
* :mod:`.check` — :func:`check_bag` (every CRC and message count verified; one MCAP
  file's magic and CRCs in :mod:`.mcap_check`);
* :mod:`.reader` — :func:`read_messages`, :func:`topic_counts`, :func:`read_parameters`,
  as :class:`BagMessage` (:mod:`.message`);
* :mod:`.salvage` — :func:`recover_mcap` for a bag whose recorder was killed;
* :mod:`.record` — the run's parameters inside the bag (the ``ums_control`` record);
* :mod:`.signals` — a bag as the offline simulator's signals
  (:func:`~.signals.signals_from_bag`; not imported here: it loads the core), on
  :mod:`.context` (the bag's scenario, topics, sample grid and ``meta``) and
  :mod:`.cdr` (fast decoding of the nodes' messages);
* :mod:`.measurements` — what an FJM observer saw in a bag
  (:func:`~.measurements.measurements_from_bag`, for ``reobserve``);
* :mod:`.errors` — :class:`BagError`, raised by all of them, and
  :class:`~.errors.BagSignalsError` (a ``ValueError``) of signal extraction.

Imports: ``core``, ``systems``, ``config``, ``interface``; never ``rclpy``, ``matplotlib``.
"""

from .check import BagCheck, check_bag
from .errors import BagError
from .message import BagMessage, ros_timestamp_ns
from .reader import read_messages, read_parameters, topic_counts
from .record import METADATA_NAME
from .salvage import recover_mcap
from .writer import BagWriter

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
