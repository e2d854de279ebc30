# EXTENSION (not in the paper): the disturbance observer of docs/design.md §1.6 on the FJM
# (the PBSMO of §1.2 plus d1_hat, d2_hat: d_hat' = l (output error), an extended state
# observer) and a PBHSMC that uses them (d_hat cancelled in the equivalent control, x1d moved
# by -d_l_hat/K, x2d by the low-passed rate of d_l_hat). Same model and run as
# fjm_pbsmo_pbhsmc.yaml; every gain below is ours, not the paper's.
# Found by hand (the extension's gains are outside `tune`'s search, which refuses the file):
# observer (s + w)^3 per channel with w = 50 rad/s (eta = 3w, 3w^2; l = w^3), mu = 1e-3 and
# r = 0 (the paper's mu hides the error from the integrators; r would bias d_hat), the
# controller of fjm_integral.yaml without the integral, k1 = k2 = 20 (reaching in ~0.4 s),
# rate low-pass 30 rad/s: 7 steps, docs/notes/disturbance-observer.md.
# Measured (ums-control tune config/fjm_robust.yaml --evaluate --workers 0 -q; 30 s, dt = 1 ms):
#   condition            settling [s]  overshoot [%]  peak |u| [N m]  e3 RMS [rad]
#   no disturbance       1.016         0.05752        25              0.0001066
#   nominal disturbance  1.016         0.09652        25              0.001233
#   plant K x0.8         1.053         0              25              0.004266
#   plant K x1.2         0.989         0.2117         25              0.002951
#   plant m x0.8         0.961         0.2037         25              0.003988
#   plant m x1.2         1.084         0              25              0.003935
#   plant J x0.8         1.012         0.06019        25              0.0001056
#   plant J x1.2         1.02          0.05465        25              0.0001136
# Result: issue 24's targets (settling <= 1.5 s, overshoot <= 0.5 %, peak |u| <= 25 N m) met
# in all 8 conditions, worst-case target ratio 1 (binding: peak |u|, the 25 N m clamp, which
# acts for the first 52 samples). 1,000 draws, K, m, J each uniform in +-20 %, the nominal
# disturbance (ums-control montecarlo config/fjm_robust.yaml --seeds 1000 --disturbance
# nominal --vary plant.K=±20% --vary plant.m=±20% --vary plant.J=±20% --design-seed 0
# --out out/mc_robust --workers 0 --no-figures): 1000 of 1000 meet every target; settling
# p95 1.101 s, worst 1.159 s; overshoot p95 0.275 %, worst 0.319 %; peak |u| 25 N m.
# Not measured: measurement noise (l = 1.25e5 passes it into d_hat), delays.
/**:
  ros__parameters:
    model: fjm
    rate: 1000.0          # [Hz], dt = 1 ms
    L: 1.0                # [m]       Table 1
    I: 2.0                # [kg m^2]
    m: 2.0                # [kg]
    K: 10.0               # [N m/rad]
    B_m: 0.5              # [N m s/rad]
    J: 0.5                # [kg m^2]
    g: 9.81               # [m/s^2]
/**/plant:
  ros__parameters:
    mode: lockstep
    duration: 30.0
    disturbance: none
    disturbance_scale: 1.0
    seed: 0
    initial_state: [0.0, 0.0, 0.0, 0.0]
    command_timeout: 0.05
/**/observer:
  ros__parameters:
    type: pbsmo
    eta: [150.0, 7500.0, 150.0, 7500.0]     # ours: 3w, 3w^2, w = 50 rad/s
    mu: [0.001, 0.001, 0.001, 0.001]        # ours: small (see above)
    w_bar: [0.3, 0.5]
    gamma: [0.1, 0.1]
    r_amplitude: [0.0, 0.0]                 # ours: r would bias d_hat by mu r
    disturbance_gain: [125000.0, 125000.0]  # extension (not in the paper): l = w^3
    initial_estimate: [0.0, 0.0, 0.0, 0.0]
/**/controller:
  ros__parameters:
    type: pbhsmc
    sigma: linear
    reference: feedforward
    c: [16.0, 0.4643]     # ours: config/fjm_integral.yaml's surfaces
    lambda: [0.47, 0.15]  # unused by linear surfaces
    alpha: 1.0
    beta: 16.48
    k1: 20.0              # ours (grid, see above)
    k2: 20.0
    phi: 1.0
    effort_limit: 25.0    # [N m] clamp
    disturbance_compensation: true  # extension (not in the paper), docs/design.md §1.6
    disturbance_rate_filter: 30.0   # [rad/s] extension: low-pass on the rate of d_l_hat
    watchdog_timeout: 0.1
