"""``core/``: the control mathematics, pure numpy (the paper's equations, docs/design.md §1-§5).

Plants (:mod:`.fjm`, :mod:`.usv`, stepped by :mod:`.plants` and, as an independent second
engine, :mod:`.mujoco_fjm`), observers (:mod:`.observers`), controllers (:mod:`.controllers`),
disturbances, the offline closed loop of docs/design.md §3 (:mod:`.simulate`; the runs
:mod:`.fjm_run`, :mod:`.usv_run`, the objects they step :mod:`.steppers`, what they return
:mod:`.sim_result`), metrics (design.md §4), the gain analysis (design.md §5), batches, Monte
Carlo (:mod:`.montecarlo`, its vessel step compiled by numba when present in
:mod:`.usv_kernel`; noise, delays and pushes of a run in :mod:`.perturbation`), tuning,
and the reference sources of the unactuated coordinate (the paper's sinusoid, trajectory
points in :mod:`.trajectory`, setpoints through the prefilter of :mod:`.reference_model`,
the protocol and the FJM's feed-forward in :mod:`.references`).
Functions and frozen dataclasses with the paper's equation numbers in their docstrings; nothing
here knows about ROS, bags or files.

Imports: no other layer; never ``rclpy``, ``rosbags``, ``mcap``, ``matplotlib``, ``yaml``.
"""
