# The ACC robust control benchmark (Wie & Bernstein, "Benchmark problems for robust control
# design", J. Guidance Control Dyn. 15(5), 1992): two masses on a frictionless line joined by
# a spring, the force u on mass 1, the position of mass 2 to control (non-colocated). As a
# system of the paper's class (Eq. 1) with x1, x2 = position, velocity of mass 1 [m, m/s] and
# x3, x4 = those of mass 2:
#   f1 = k (x3 - x1)/m1,  g = 1/m1,  f2 = k (x1 - x3)/m2,
# the benchmark's numbers m1 = m2 = 1 kg and the nominal spring k = 1 N/m; the benchmark's
# true k lies within [0.5, 2] (true_values below: the nominal; the tuner's conditions vary
# k, m1, m2 by +-20 %, docs/notes/class1-systems.md). The reference of mass 2 (ours, the benchmark
# regulates): x3d = 0.5 sin(0.5 t) m; x1d is solved from f2 (the flat-output feed-forward
# x1d = x3d + m2 x3d''/k). d2 (disturbance: nominal) is a force 0.1 sin 2t N on mass 2 (ours).
# Observer and controller: the paper's PBSMO + PBHSMC (tanh potentials); the gains are ours,
# found by ums-control tune (below; docs/notes/class1-systems.md) against system.targets with
# the benchmark's |u| <= 1 N as a hard target, and satisfy Lemma 3 (mu2 < mu1*eta1,
# mu4 < mu3*eta3); ums-control check-gains: PASS. They do not meet every target: |u| <= 1 N
# holds everywhere, but x3 does not settle into the 2 % band (+-0.01 m) within 15 s where the
# plant differs from the model (below).
#
# Robust gains for twomass_pbsmo_pbhsmc's scheme, found by CMA-ES (ums-control tune):
#   ums-control tune config/twomass_pbsmo_pbhsmc.yaml --generations 10 --hard peak_effort --sigma0 0.5 --screen-duration 20 --workers 0 --out /tmp/tune-out/twomass_hard --write /tmp/tune-out/twomass_hard/twomass_pbsmo_pbhsmc.yaml
#   10 generations x 12 candidates, seed 1, 80 simulated, 40 pruned by the docs/design.md §5 checks; screening 20 s, confirmation 30 s; 4 min on in-process.
# Objective: the worst case over every run of every condition of the largest target ratio (<= 1 meets every target), plus 0.1 per 10 N/s of effort TV above 10 N/s (a preference).
# Hard targets (met first; a candidate missing one ranks behind every one that meets them): peak_effort.
# Targets in every condition: settling (2 % band) <= 15 s, overshoot <= 20 %, peak |u| <= 1 N.
# Conditions: no disturbance; nominal disturbance; plant k x0.8; plant k x1.2; plant m1 x0.8; plant m1 x1.2; plant m2 x0.8; plant m2 x1.2 (plant-only: observer and controller keep the nominal model).
# Worst case over the conditions (30 s, dt = 1 ms):
#   worst settling time = not settled (in 7 of 8 conditions)
#   worst overshoot = 4.4293 %
#   worst peak |u| = 0.879 N
#   worst e3 RMS = 0.0409 m
# Gain analysis: SPR margins 0.776, 0.205 (> 0); boundary layer rho = 0.000792 (< 1); sliding dynamics a = 1.96 > b = 0.01915, slowest decay 0.438 1/s.
# Result: worst-case target ratio 16.13, binding settling in 'plant m2 x0.8': NOT every target met. Hard targets (peak_effort): met.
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
    eta: [3.488, 78.75, 0.908, 20.81]
    mu: [0.4719, 0.8696, 0.2568, 0.02837]
    w_bar: [0.2251, 1.125]
    gamma: [0.1, 0.1]
    r_amplitude: [0.1, 0.05]
    initial_estimate: [0.0, 0.0, 0.0, 0.0]
/**/controller:
  ros__parameters:
    type: pbhsmc
    sigma: tanh
    reference: feedforward
    c: [1.464, 0.1149]
    lambda: [1.339, 0.1667]
    alpha: 0.9855
    beta: 1.763
    k1: 0.01014
    k2: 1.0
    phi: 1.257
    effort_limit: 0.0
    watchdog_timeout: 0.1
