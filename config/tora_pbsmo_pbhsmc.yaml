# The TORA, translational oscillator with a rotational actuator (Bupp, Bernstein & Coppola,
# "A benchmark problem for nonlinear control design", Int. J. Robust Nonlinear Control 8,
# 1998): a cart on a linear spring, moved only through an eccentric rotor. The benchmark's
# normalised equations, in its cascade form with the rotor's angular acceleration as the
# input: x1, x2 = rotor angle, rate [rad, rad/s] (actuated), x3 = xi + eps sin(theta),
# x4 = its rate (xi the normalised cart position; x3 = xi when the rotor is at 0),
#   f1 = 0,  g = 1,  f2 = -x3 + eps sin x1,
# eps = 0.2 (the benchmark's physical parameters; time and lengths normalised). Regulation:
# x3d = 0 from the displaced cart x3(0) = 0.5; x1d is solved from f2 (asin(0) = 0, the
# branch nearest 0). d2 (disturbance: nominal) is a force 0.02 sin 2t on the cart (ours).
# Observer and controller: the paper's PBSMO + PBHSMC (tanh potentials); the gains are ours,
# from the search in docs/notes/class1-systems.md (true eps = 0.16, 0.2, 0.24), and satisfy
# Lemma 3 (mu2 < mu1*eta1, mu4 < mu3*eta3).
/**:
  ros__parameters:
    model: class1
    rate: 1000.0
    system:
      name: tora
      constants: [eps]
      values: [0.2]
      f1: "0"
      g: "1"
      f2: "-x3 + eps*sin(x1)"
      x3d: "0"
      x1d: ""
      state_units: [rad, rad/s, "", ""]
      effort_unit: rad/s^2
      targets:           # ums-control tune's (docs/systems.md "Tuning targets"), ours
        settling_time: 20.0   # about 3 periods of the cart's oscillation (2 pi, normalised)
        overshoot: 10.0       # past 0, % of x3(0)
        peak_effort: 2.0      # normalised rotor acceleration
        effort_tv_rate: 20.0  # chattering preference above 20 (effort unit)/s
/**/plant:
  ros__parameters:
    mode: lockstep
    duration: 30.0
    disturbance: none
    disturbance_scale: 1.0
    seed: 0
    initial_state: [0.0, 0.0, 0.5, 0.0]
    command_timeout: 0.05
    true_values: [0.2]
    d1: "0"
    d2: "0.02*sin(2*t)"
    joint_names: [rotor, cart]
/**/observer:
  ros__parameters:
    type: pbsmo
    eta: [1.773, 19.89, 1.764, 0.5766]
    mu: [1.021, 0.5936, 1.15, 0.4536]
    w_bar: [0.3, 0.5]
    gamma: [0.1, 0.1]
    r_amplitude: [0.1, 0.05]
    initial_estimate: [0.0, 0.0, 0.5, 0.0]
/**/controller:
  ros__parameters:
    type: pbhsmc
    sigma: tanh
    reference: feedforward
    c: [10.33, 0.1219]
    lambda: [0.1341, 0.3247]
    alpha: 1.0
    beta: 4.224
    k1: 0.3269
    k2: 1.0
    phi: 0.1746
    effort_limit: 0.0
    watchdog_timeout: 0.1
