# A path of the vessel, as the controller would receive it on controller/path
# (nav_msgs/Path in the odom frame; docs/robots.md, "Commanding the controller"):
# three waypoints, a turn of 26.6 degrees at (30, 0); then zero surge with the heading held.
#   ums-control simulate usv_pbhsmc --duration 80 --reference config/references/vessel_path.yaml
paths:
  - stamp: 0.0                 # header.stamp [s] (simulated time)
    poses: [[0.0, 0.0], [30.0, 0.0], [60.0, 15.0]]   # (x, y) [m]
