"""``bench/``: the figures of ``ums-control benchmark`` (printed, never asserted in tests).

* :mod:`.bag_writing` — writing a 30 s FJM bag through :class:`~ums_control.bag.BagWriter`;
* :mod:`.parts` — the parts of the benchmark and what each produced (``--quick``, CI);
* :mod:`.ros_suite` — the ROS part, every part in one run: start-up to sample 0
  (:mod:`.startup`), real time at 1 kHz (:mod:`.ros`), the bare rclpy ring, the lock-step
  pipeline and composed mode with their per-sample breakdown (:mod:`.lockstep`,
  :mod:`.breakdown`);
* :mod:`.load` — ``--load``: 2 kHz, two namespaced systems, the 10-minute soak,
  recorder stalls.

Imports: ``core``, ``systems``, ``config``, ``interface``, ``markers``, ``bag``, ``analysis``,
``studies``, ``system``, ``ros``.
"""
