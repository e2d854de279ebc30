"""``bench/``: the figures of ``ums-control benchmark`` (printed, never asserted in tests).

* :mod:`.bag_writing` — writing a 30 s FJM bag through :class:`~ums_control.bag.BagWriter`;
* :mod:`.ros` — the ROS part: lock-step pipeline against a bare rclpy ring, real time
  at 1 kHz, start-up to sample 0 (:mod:`.startup`), composed mode;
* :mod:`.load` — ``--load``: 2 kHz, two namespaced systems, the 10-minute soak,
  recorder stalls.

Imports: ``core``, ``systems``, ``config``, ``interface``, ``markers``, ``bag``, ``analysis``,
``studies``, ``system``, ``ros``.
"""
