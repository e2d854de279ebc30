# Robust gains for fjm_pbsmo_pbhsmc's scheme, found by CMA-ES (ums-control tune):
#   ums-control tune fjm_pbsmo_pbhsmc --generations 200 --seed 1 --workers 1 --out /tmp/tfj --write /tmp/tfj/fjm_tuned.yaml
#   200 generations x 12 candidates, seed 1, 1948 simulated, 452 pruned by the SPEC §5 checks; screening 11 s, confirmation 30 s; 35 min on dask LocalCluster (1 worker processes).
# Objective: the worst case over every run of every condition of the largest target ratio (<= 1 meets every target), plus 0.1 per 40 N m/s of torque TV above 40 N m/s (a preference).
# Targets in every condition: settling (2 % band) <= 1.5 s, overshoot <= 0.5 %, peak |u| <= 25 N m.
# Conditions: no disturbance; nominal disturbance; plant K x0.8; plant K x1.2; plant m x0.8; plant m x1.2; plant J x0.8; plant J x1.2 (plant-only: observer and controller keep the nominal model).
# Worst case over the conditions (30 s, dt = 1 ms):
#   worst settling time = 4.821 s
#   worst overshoot = 2.6203 %
#   worst peak torque = 168.097 N m
#   worst e3 RMS = 0.017 rad
# Gain analysis: SPR margins 4.16, 0.213 (> 0); boundary layer rho = 0.0303 (< 1); sliding dynamics a = 10.71 > b = 7.803, slowest decay 0.902 1/s.
# Result: worst-case target ratio 6.724, binding peak_effort in 'no disturbance': NOT every target met.
# The peak is the first command, u_0 = J (2.837 c1 lambda1 + (beta/alpha) c2 lambda2 + k1 + k2) = 168.1 N m, the same in every condition (docs/studies.md).
# Caution (docs/studies.md): the targets are infeasible for this controller as measured. With K or m at +-20 % no gain set found settles within 1.5 s under 25 N m (best worst-case ratio 22.8 with the command clamped at 25 N m, 48.1 without; binding: m or K x0.8): the feed-forward uses the nominal model and there is no integral action.
/**:
  ros__parameters:
    model: fjm
    rate: 1000.0
    L: 1.0
    I: 2.0
    m: 2.0
    K: 10.0
    B_m: 0.5
    J: 0.5
    g: 9.81
/**/plant:
  ros__parameters:
    mode: lockstep
    duration: 30.0
    disturbance: none
    disturbance_scale: 1.0
    seed: 0
    initial_state: [0.0, 0.0, 0.0, 0.0]
    command_timeout: 0.05
    engine: builtin
/**/observer:
  ros__parameters:
    type: pbsmo
    eta: [0.3094, 0.5203, 145.9, 0.2991]
    mu: [14.03, 0.1804, 0.01756, 2.349]
    w_bar: [0.1643, 0.7919]
    gamma: [0.1, 0.1]
    r_amplitude: [0.1, 0.05]
    initial_estimate: [0.0, 0.0, 0.0, 0.0]
/**/controller:
  ros__parameters:
    type: pbhsmc
    sigma: tanh
    reference: feedforward
    c: [19.98, 6.486]
    lambda: [0.536, 1.203]
    alpha: 0.6038
    beta: 18.58
    k1: 64.71
    k2: 1.0
    phi: 1.31
    effort_limit: 0.0
    watchdog_timeout: 0.1
