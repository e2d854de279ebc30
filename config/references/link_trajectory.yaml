# A trajectory of the FJM's link, as the controller would receive it on
# controller/joint_trajectory (docs/robots.md, "Commanding the controller"):
# 0 -> 0.3 rad in 2 s, hold; at t = 5 s a second trajectory replaces the rest: -> -0.2 rad.
#   ums-control simulate fjm_pbsmo_pbhsmc --duration 10 --reference config/references/link_trajectory.yaml
joint_names: [link]
trajectories:
  - stamp: 0.0                 # header.stamp [s] (simulated time)
    points:
      - {time_from_start: 2.0, positions: [0.3]}
  - stamp: 5.0
    points:
      - {time_from_start: 2.0, positions: [-0.2]}
