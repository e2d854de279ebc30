/**:
  ros__parameters:
    model: class1
    rate: 1000.0
    system:
      name: two_mass
      constants: [k, m1, m2]
      values: [1.0, 1.0, 1.0]
      f1: "k*(x3 - x1)/m1"
      g: "1/m1"
      f2: "k*(x1 - x3)/m2"
      x3d: "0"
      x1d: ""
      state_units: [m, m/s, m, m/s]
      effort_unit: "N"   # quoted: ROS 2 reads an unquoted N as the boolean false
      targets:           # the ACC benchmark's (Wie & Bernstein 1992)
        settling_time: 15.0   # |x3| <= 0.1 m after 15 s
        settling_band: 0.1    # [m] the benchmark's band
        overshoot: 20.0       # not scored: undefined for an impulse from x3(0) = 0
        peak_effort: 1.0      # |u| <= 1 N
        effort_tv_rate: 10.0  # ours: chattering preference above 10 N/s
/**/plant:
  ros__parameters:
    mode: lockstep
    duration: 30.0
    disturbance: none
    disturbance_scale: 1.0
    seed: 0
    initial_state: [0.0, 0.0, 0.0, 1.0]   # the unit impulse on mass 2: x4(0) = 1/m2
    command_timeout: 0.05
    true_values: [1.0, 1.0, 1.0]
    d1: "0"
    d2: "0.1*sin(2*t)/m2"
    joint_names: [mass1, mass2]
/**/observer:
  ros__parameters:
    type: pbsmo
    eta: [30.0, 300.0, 30.0, 300.0]
    mu: [0.001, 0.001, 0.001, 0.001]
    w_bar: [0.3, 0.5]
    gamma: [0.1, 0.1]
    r_amplitude: [0.0, 0.0]
    disturbance_gain: [1000.0, 1000.0]
    initial_estimate: [0.0, 0.0, 0.0, 0.0]
/**/controller:
  ros__parameters:
    type: pbhsmc
    sigma: linear
    reference: feedforward
    c: [2.4, 0.2]
    lambda: [0.47, 0.15]
    alpha: 1.0
    beta: 1.0
    k1: 0.5
    k2: 0.5
    phi: 1.0
    effort_limit: 1.0
    disturbance_compensation: true
    disturbance_rate_filter: 30.0
    watchdog_timeout: 0.1
