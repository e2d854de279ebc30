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
# found by ums-control tune (below; docs/notes/class1-systems.md) against system.targets, and
# satisfy Lemma 3 (mu2 < mu1*eta1, mu4 < mu3*eta3); ums-control check-gains: PASS.
#
# Robust gains for ballbeam_pbsmo_pbhsmc's scheme, found by CMA-ES (ums-control tune):
#   ums-control tune config/ballbeam_pbsmo_pbhsmc.yaml --generations 20 --sigma0 0.5 --screen-duration 15 --workers 0 --out /tmp/tune-out/ballbeam --write /tmp/tune-out/ballbeam/ballbeam_pbsmo_pbhsmc.yaml
#   20 generations x 12 candidates, seed 1, 181 simulated, 59 pruned by the docs/design.md §5 checks; screening 15 s, confirmation 30 s; 25 min on in-process.
# Objective: the worst case over every run of every condition of the largest target ratio (<= 1 meets every target), plus 0.1 per 20 rad/s^2/s of effort TV above 20 rad/s^2/s (a preference).
# Targets in every condition: settling (2 % band) <= 5 s, overshoot <= 5 %, peak |u| <= 2 rad/s^2.
# Conditions: no disturbance; nominal disturbance; plant B x0.8; plant B x1.2; plant G x0.8; plant G x1.2 (plant-only: observer and controller keep the nominal model).
# Worst case over the conditions (30 s, dt = 1 ms):
#   worst settling time = 3.205 s
#   worst overshoot = 1.7393 %
#   worst peak |u| = 1.411 rad/s^2
#   worst e3 RMS = 0.00191 m
# Gain analysis: SPR margins 0.0259, 2.1 (> 0); boundary layer rho = 0.0267 (< 1); sliding dynamics a = 2.986 > b = 1.074, slowest decay 0.9 1/s.
# Result: worst-case target ratio 0.7054, binding peak_effort in 'plant B x1.2': every target met.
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
    eta: [1.035, 71.08, 125.1, 0.1218]
    mu: [0.2078, 0.1892, 0.02081, 0.5055]
    w_bar: [0.3215, 0.7674]
    gamma: [0.1, 0.1]
    r_amplitude: [0.1, 0.05]
    initial_estimate: [0.0, 0.0, 0.0, 0.0]
/**/controller:
  ros__parameters:
    type: pbhsmc
    sigma: tanh
    reference: feedforward
    c: [9.073, 0.8708]
    lambda: [0.3291, 1.233]
    alpha: 0.8359
    beta: -2.703
    k1: 0.06977
    k2: 1.0
    phi: 0.03346
    effort_limit: 0.0
    watchdog_timeout: 0.1
