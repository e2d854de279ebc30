# Setpoints of the FJM's link, as the controller would receive them on controller/setpoint
# (docs/robots.md, "Commanding the controller"), each through the reference model.
#   ums-control simulate fjm_pbsmo_pbhsmc --duration 12 --reference config/references/link_setpoints.yaml
setpoints:
  - {time: 0.0, value: 0.3}    # [s], [rad]
  - {time: 6.0, value: -0.2}
