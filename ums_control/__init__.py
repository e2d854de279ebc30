"""ums_control: observer-based sliding mode control of underactuated mechanical systems.

The tree is the architecture; each layer imports only the layers before it (its
docstring's ``Imports:`` line, enforced by ``test/package/test_layers.py``):

==============  ==========================================================================
``core/``       the control mathematics, pure numpy (plants, observers, controllers,
                the offline closed loop, metrics, gain analysis, Monte Carlo, tuning)
``interface``   topic names, message layouts and conversions, without rclpy
``systems/``    one description per system (FJM, USV, plug-ins) and their registry
``markers``     the plant drawn as marker geometry, without rclpy
``params/``     every parameter declared once: the table, its checks, help and docs text
``config``      scenario parameter files: loading, validation, frozen dataclasses
``bag/``        rosbag2/MCAP bags: writing, reading, salvage, signals
``analysis/``   metrics reports, the paper's figures, reproduction tables, comparisons
``studies/``    Monte Carlo, sweeps and tuning over many runs
``system/``     a whole system: node table, launcher (nodes as processes), demo
``ros/``        the ROS 2 nodes, their base and their composition in one process
``bench/``      the benchmark harness of ``ums-control benchmark``
``cli/``        the ``ums-control`` command line
==============  ==========================================================================

See ``docs/index.md`` for the documentation of each.
"""

__version__ = "0.1.0"
