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
# found by ums-control tune (below; docs/notes/class1-systems.md) against system.targets, and
# satisfy Lemma 3 (mu2 < mu1*eta1, mu4 < mu3*eta3); ums-control check-gains: PASS. They do
# not meet every target: the overshoot (in eps x0.8) and the peak effort bind (below).
#
# Robust gains for tora_pbsmo_pbhsmc's scheme, found by CMA-ES (ums-control tune):
#   ums-control tune config/tora_pbsmo_pbhsmc.yaml --generations 30 --sigma0 0.5 --screen-duration 25 --workers 0 --out /tmp/tune-out/tora --write /tmp/tune-out/tora/tora_pbsmo_pbhsmc.yaml
#   30 generations x 12 candidates, seed 1, 263 simulated, 97 pruned by the docs/design.md §5 checks; screening 25 s, confirmation 30 s; 39 min on in-process.
# Objective: the worst case over every run of every condition of the largest target ratio (<= 1 meets every target), plus 0.1 per 20 rad/s^2/s of effort TV above 20 rad/s^2/s (a preference).
# Targets in every condition: settling (2 % band) <= 20 s, overshoot <= 10 %, peak |u| <= 2 rad/s^2.
# Conditions: no disturbance; nominal disturbance; plant eps x0.8; plant eps x1.2 (plant-only: observer and controller keep the nominal model).
# Worst case over the conditions (30 s, dt = 1 ms):
#   worst settling time = 7.925 s
#   worst overshoot = 43.7329 %
#   worst peak |u| = 8.724 rad/s^2
#   worst e3 RMS = 0.0115 (x3 unit)
# Gain analysis: SPR margins 1.24, 0.342 (> 0); boundary layer rho = 0.00407 (< 1); sliding dynamics a = 2.987 > b = 0.015, slowest decay 0.905 1/s.
# Result: worst-case target ratio 4.373, binding overshoot in 'plant eps x0.8': NOT every target met.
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
    eta: [1.886, 4.786, 1.827, 0.4013]
    mu: [1.438, 1.471, 0.5066, 0.5835]
    w_bar: [0.1468, 0.4313]
    gamma: [0.1, 0.1]
    r_amplitude: [0.1, 0.05]
    initial_estimate: [0.0, 0.0, 0.5, 0.0]
/**/controller:
  ros__parameters:
    type: pbhsmc
    sigma: tanh
    reference: feedforward
    c: [19.51, 0.1033]
    lambda: [0.1531, 0.1452]
    alpha: 0.2886
    beta: 5.362
    k1: 0.3445
    k2: 1.0
    phi: 0.09545
    effort_limit: 0.0
    watchdog_timeout: 0.1
