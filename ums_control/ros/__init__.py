"""``ros/``: the ROS 2 Jazzy nodes, thin rclpy adapters around :mod:`ums_control.core`.

* :mod:`.plant_node` — :class:`~.plant_node.PlantNode`, the FJM / USV simulator
  (lock-step or realtime): its samples :mod:`.plant_sampling`, its lock-step
  handshake :mod:`.plant_lockstep`, its realtime ticks :mod:`.plant_realtime`;
* :mod:`.observer_node` — :class:`~.observer_node.ObserverNode`, SMO / PBSMO;
* :mod:`.controller_node` — :class:`~.controller_node.ControllerNode`, HSMC / PBHSMC
  (FJM) or the USV PBHSMC; :mod:`.reference_inbox` — its trajectory and setpoint commands;
* :mod:`.recorder_node` — every topic of a system into a bag (:mod:`ums_control.bag`):
  the log times :mod:`.recorder_stamps`, the run's parameters :mod:`.recorder_params`;
* :mod:`.runner` — the shared ``main()`` (:func:`~.runner.run_node`,
  :mod:`.runner.process`) and the node base class :class:`~.runner.UmsNode`
  (:mod:`.runner.node`); :mod:`.managed` — the lifecycle base of the observer and
  controller; :mod:`.params` — parameters declared from the scenario schema;
  :mod:`.stop` — the quiet stop on SIGINT / SIGTERM;
* :mod:`.compose` — the three nodes in one process (``python -m
  ums_control.ros.compose``): it imports the nodes, which import only their base;
  :mod:`.fuse` — observer and controller in one process, the estimate handed to the
  controller by a function call (``python -m ums_control.ros.fuse``, ``run --fuse``);
* :mod:`.replay` — a bag republished with its recorded timing (``ums-control replay``).

Topic names, message layouts and conversions are in :mod:`ums_control.interface`
(no rclpy). Importing this package does not import rclpy; its modules do. It
imports :mod:`.stop` (standard library only), which, in a node process only, makes
SIGINT / SIGTERM request a quiet stop before the node module's imports begin.

Imports: ``core``, ``systems``, ``config``, ``params``, ``interface``, ``markers``, ``bag``,
``system``; ``rclpy`` and the message packages.
"""

from . import stop as stop  # first: a node process's stop handlers (see .stop)
