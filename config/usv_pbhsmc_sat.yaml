# The paper's USV case study (Sec. 5.2): PBHSMC of Eqs. 54-61 with full-state feedback,
# saturation potentials. Gains as printed; phi is ours. Desired line x_d = y_d = t,
# psi_d = atan2(1, 1) = pi/4 (SPEC §2). Disturbance: the paper's 2(-0.5 + rand) per channel,
# held per sample, seeded.
/**:
  ros__parameters:
    model: usv
    rate: 1000.0          # [Hz]
    m11: 200.0            # [kg]
    m22: 250.0            # [kg]
    m33: 80.0             # [kg m^2]
    d11: 70.0             # [kg/s]
    d22: 100.0            # [kg/s]
    d33: 50.0             # [kg m^2/s]
    path_velocity: [1.0, 1.0]
/**/plant:
  ros__parameters:
    mode: lockstep
    duration: 100.0
    disturbance: uniform
    disturbance_scale: 1.0
    seed: 0
    initial_state: [2.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    command_timeout: 0.05
/**/controller:
  ros__parameters:
    type: pbhsmc
    sigma: saturation
    c: [1.0, 1.25, 13.0]
    lambda: [2.0, 1.05, 1.4]
    alpha: 0.001
    beta: 90.0
    k1: 0.001
    k2: 100.0
    k3: 0.001
    k4: 100.0
    phi: 0.1              # ours
    effort_limit: [0.0, 0.0]
    watchdog_timeout: 0.1
