# The ball and beam (Hauser, Sastry & Kokotovic, "Nonlinear control via approximate
# input-output linearization: the ball and beam example", IEEE TAC 37(3), 1992): a ball
# rolling on a beam whose angle is actuated. x1, x2 = beam angle, rate [rad, rad/s]
# (actuated: the torque is feedback-linearised so that the input is the beam's angular
# acceleration), x3, x4 = ball position, velocity [m, m/s] (unactuated):
#   f1 = 0,  g = 1,  f2 = B (x3 x2^2 - G sin x1),
# the paper's B = M/(J_b/R^2 + M) = 0.7143 (a solid ball) and G = 9.81 m/s^2. f2 depends on
# x2, so x1d is given: the approximate inversion that drops the centripetal term,
# -B G sin x1d = x3d'', i.e. x1d = asin(-x3d''/(B G)). Reference (ours): x3d = 0.2 sin 0.5t m.
# The coupling kappa = df2/dx1 = -B G cos x1 is negative, so beta < 0 (docs/design.md §9
# "Signs"). d2 (disturbance: nominal) is 0.02 sin 2t m/s^2 on the ball (ours).
# Observer and controller: the paper's PBSMO + PBHSMC (tanh potentials); the gains are ours,
# from the search in docs/notes/class1-systems.md (true B = 0.6, a hollow ball, and 0.7143),
# and satisfy Lemma 3 (mu2 < mu1*eta1, mu4 < mu3*eta3).
/**:
  ros__parameters:
    model: class1
    rate: 1000.0
    system:
      name: ball_beam
      constants: [B, G]
      values: [0.7143, 9.81]
      f1: "0"
      g: "1"
      f2: "B*(x3*x2**2 - G*sin(x1))"
      x3d: "0.2*sin(0.5*t)"
      x1d: "asin(0.05*sin(0.5*t)/(B*G))"
      state_units: [rad, rad/s, m, m/s]
      effort_unit: rad/s^2
      targets:           # ums-control tune's (docs/systems.md "Tuning targets"), ours
        settling_time: 5.0    # 2 % band of 0.2 m, a quarter period of x3d
        overshoot: 5.0
        peak_effort: 2.0      # beam angular acceleration [rad/s^2]
        effort_tv_rate: 20.0  # chattering preference above 20 rad/s^3
/**/plant:
  ros__parameters:
    mode: lockstep
    duration: 30.0
    disturbance: none
    disturbance_scale: 1.0
    seed: 0
    initial_state: [0.0, 0.0, 0.0, 0.0]
    command_timeout: 0.05
    true_values: [0.7143, 9.81]
    d1: "0"
    d2: "0.02*sin(2*t)"
    joint_names: [beam, ball]
/**/observer:
  ros__parameters:
    type: pbsmo
    eta: [4.305, 28.51, 14.37, 0.8847]
    mu: [0.1082, 0.1995, 0.06909, 0.7562]
    w_bar: [0.3, 0.5]
    gamma: [0.1, 0.1]
    r_amplitude: [0.1, 0.05]
    initial_estimate: [0.0, 0.0, 0.0, 0.0]
/**/controller:
  ros__parameters:
    type: pbhsmc
    sigma: tanh
    reference: feedforward
    c: [4.881, 1.001]
    lambda: [0.6342, 1.971]
    alpha: 1.0
    beta: -2.69
    k1: 0.05741
    k2: 1.0
    phi: 0.1199
    effort_limit: 0.0
    watchdog_timeout: 0.1
