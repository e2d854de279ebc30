# The flexible-joint manipulator of Sec. 5.1 written as a system of the paper's class
# (Eq. 1), not by its name: Eq. 48 with x1 = q_m, x2 = dq_m, x3 = q_l, x4 = dq_l,
#   f1 = (K/J)(x3 - x1) - (B_m/J) x2,  g = 1/J,  f2 = (K/I)(x1 - x3) - (m g L/I) sin x3,
# and Table 1's values (L = 1 m, I = 2 kg m^2, m = 2 kg, K = 10 N m/rad,
# B_m = 0.5 N m s/rad, J = 0.5 kg m^2, g = 9.81 m/s^2). x1d is not given: it is solved
# from f2(x1d, x3d) = x3d'' (the FJM's feed-forward). Observer and controller are those of
# fjm_pbsmo_pbhsmc.yaml (the paper's PBSMO + PBHSMC, tanh potentials). With the same
# disturbance this run equals `model: fjm` to <= 1e-9 over 30 s (test/test_systems_class1.py).
/**:
  ros__parameters:
    model: class1
    rate: 1000.0
    system:
      name: fjm
      constants: [L, I, m, K, B_m, J, g]
      values: [1.0, 2.0, 2.0, 10.0, 0.5, 0.5, 9.81]
      f1: "(K/J)*(x3 - x1) - (B_m/J)*x2"
      g: "1/J"
      f2: "(K/I)*(x1 - x3) - (m*g*L/I)*sin(x3)"
      x3d: "0.5*sin(t) + sin(0.5*t)"
      x1d: ""
      state_units: [rad, rad/s, rad, rad/s]
      effort_unit: N m
/**/plant:
  ros__parameters:
    mode: lockstep
    duration: 30.0
    disturbance: none
    disturbance_scale: 1.0
    seed: 0
    initial_state: [0.0, 0.0, 0.0, 0.0]
    command_timeout: 0.05
    true_values: [1.0, 2.0, 2.0, 10.0, 0.5, 0.5, 9.81]
    # the FJM's nominal disturbance (0.1 sin 2t N m on the motor, 0.2 sin 3t N m on the
    # link) as accelerations: d1 = d_m/J, d2 = d_l/I
    d1: "0.1*sin(2*t)/J"
    d2: "0.2*sin(3*t)/I"
    joint_names: [motor, link]
/**/observer:
  ros__parameters:
    type: pbsmo
    eta: [0.55, 0.21, 0.44, 0.65]
    mu: [0.2, 0.88, 0.12, 0.28]
    w_bar: [0.3, 0.5]
    gamma: [0.1, 0.1]
    r_amplitude: [0.1, 0.05]
    initial_estimate: [0.0, 0.0, 0.0, 0.0]
/**/controller:
  ros__parameters:
    type: pbhsmc
    sigma: tanh
    reference: feedforward
    c: [4.5, 5.0]
    lambda: [0.47, 0.15]
    alpha: 7.2
    beta: 3.8
    k1: 1.15
    k2: 1.0
    phi: 0.1
    effort_limit: 0.0
    watchdog_timeout: 0.1
