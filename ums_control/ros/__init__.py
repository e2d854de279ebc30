"""ROS 2 Jazzy nodes of ums_control: thin rclpy adapters around :mod:`ums_control.core`.

* :mod:`.plant_node` — :class:`~.plant_node.PlantNode`, the FJM / USV simulator
  (lock-step or realtime);
* :mod:`.observer_node` — :class:`~.observer_node.ObserverNode`, SMO / PBSMO;
* :mod:`.controller_node` — :class:`~.controller_node.ControllerNode`, HSMC / PBHSMC
  (FJM) or the USV PBHSMC;
* :mod:`.params` — parameters declared from the scenario schema;
* :mod:`.runner` — the shared ``main()`` (:func:`~.runner.run_node`), the node base
  class and the composed single-process system;
* :mod:`.managed` — the lifecycle base of the observer and controller;
* :mod:`.stop` — the quiet stop on SIGINT / SIGTERM.

Topic names, message layouts and conversions are in :mod:`ums_control.interface`
(no rclpy). Importing this package does not import rclpy; its modules do. It
imports :mod:`.stop` (standard library only), which, in a node process only, makes
SIGINT / SIGTERM request a quiet stop before the node module's imports begin.
"""

from . import stop as stop  # first: a node process's stop handlers (see .stop)
