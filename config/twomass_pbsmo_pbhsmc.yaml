# The ACC robust control benchmark (Wie & Bernstein, "Benchmark problems for robust control
# design", J. Guidance Control Dyn. 15(5), 1992): two masses on a frictionless line joined by
# a spring, the force u on mass 1, the position of mass 2 to control (non-colocated). As a
# system of the paper's class (Eq. 1) with x1, x2 = position, velocity of mass 1 [m, m/s] and
# x3, x4 = those of mass 2:
#   f1 = k (x3 - x1)/m1,  g = 1/m1,  f2 = k (x1 - x3)/m2,
# the benchmark's numbers m1 = m2 = 1 kg and the nominal spring k = 1 N/m; the benchmark's
# true k lies within [0.5, 2] (true_values below: the nominal; the gains were searched over
# k = 0.5, 1, 2, docs/notes/class1-systems.md). The reference of mass 2 (ours, the benchmark
# regulates): x3d = 0.5 sin(0.5 t) m; x1d is solved from f2 (the flat-output feed-forward
# x1d = x3d + m2 x3d''/k). d2 (disturbance: nominal) is a force 0.1 sin 2t N on mass 2 (ours).
# Observer and controller: the paper's PBSMO + PBHSMC (tanh potentials); the gains are ours,
# from the search in docs/notes/class1-systems.md, and satisfy Lemma 3
# (mu2 < mu1*eta1, mu4 < mu3*eta3).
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
      x3d: "0.5*sin(0.5*t)"
      x1d: ""
      state_units: [m, m/s, m, m/s]
      effort_unit: "N"   # quoted: ROS 2 reads an unquoted N as the boolean false
      targets:           # ums-control tune's (docs/systems.md "Tuning targets")
        settling_time: 15.0   # the ACC benchmark's 15 s
        overshoot: 20.0       # ours: the benchmark bounds none
        peak_effort: 1.0      # the benchmark's |u| <= 1 N
        effort_tv_rate: 10.0  # ours: chattering preference above 10 N/s
/**/plant:
  ros__parameters:
    mode: lockstep
    duration: 30.0
    disturbance: none
    disturbance_scale: 1.0
    seed: 0
    initial_state: [0.0, 0.0, 0.0, 0.0]
    command_timeout: 0.05
    true_values: [1.0, 1.0, 1.0]
    d1: "0"
    d2: "0.1*sin(2*t)/m2"
    joint_names: [mass1, mass2]
/**/observer:
  ros__parameters:
    type: pbsmo
    eta: [3.033, 23.77, 0.5135, 43.48]
    mu: [0.5688, 1.099, 0.09984, 0.01955]
    w_bar: [0.3, 0.5]
    gamma: [0.1, 0.1]
    r_amplitude: [0.1, 0.05]
    initial_estimate: [0.0, 0.0, 0.0, 0.0]
/**/controller:
  ros__parameters:
    type: pbhsmc
    sigma: tanh
    reference: feedforward
    c: [0.5857, 0.1112]
    lambda: [1.456, 0.2235]
    alpha: 1.0
    beta: 2.004
    k1: 0.01699
    k2: 1.0
    phi: 0.9357
    effort_limit: 0.0
    watchdog_timeout: 0.1
