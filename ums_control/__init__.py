"""ums_control: observer-based sliding mode control of underactuated mechanical systems.

The control mathematics lives in :mod:`ums_control.core` (pure numpy, never imports
rclpy); :mod:`ums_control.ros` holds the thin rclpy node adapters.
"""

__version__ = "0.1.0"
