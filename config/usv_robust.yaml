/**:
  ros__parameters:
    model: usv
    rate: 1000.0
    m11: 200.0
    m22: 250.0
    m33: 80.0
    d11: 70.0
    d22: 100.0
    d33: 50.0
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
    sigma: tanh
    c: [71.23, 3.136, 5.665]
    lambda: [0.6887, 2.366, 2.03]
    alpha: 0.01038
    beta: 6.433
    k1: 0.0005121
    k2: 20.0
    k3: 0.05308
    k4: 20.0
    phi: 0.06207
    effort_limit: [1000.0, 500.0]
    watchdog_timeout: 0.1
    guidance: ilos        # extension (not in the paper): docs/design.md §2.1
    ilos_lookahead: 2.0   # [m]
    ilos_kappa: 0.05
    ilos_bandwidth: 3.0   # [rad/s]
