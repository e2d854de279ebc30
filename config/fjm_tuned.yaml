# Our tuned gains for the proposed scheme (SPEC §6): PBSMO with the paper's observer gains
# (unchanged) + PBHSMC with tanh potentials, i.e. config/fjm_pbsmo_pbhsmc.yaml except the
# controller gains c, lambda, alpha, beta, k1, k2 (phi = 0.1 and everything else kept).
# Found with ums_control.core.tuning.search_fjm_gains(
#     load_scenario("fjm_pbsmo_pbhsmc").scenario, n_candidates=4096, seed=2026, duration=30.0)
# (defaults: screen_duration=12 s, n_confirm=16, batch_size=512): log-uniform draws passing
# the SPEC §5 pre-checks (8666 drawn, 4570 rejected), no disturbance; among the candidates
# that meet Table 2's claim (settling <= 2.5 s, overshoot < 0.5 %) the smallest peak torque
# above the reference's own feed-forward peak (17.27 N m), then the least chattering.
# Measured (core.simulate.simulate, 30 s, dt = 1 ms, SPEC §4 metrics):
#   no disturbance:      settling time = 1.970 s, overshoot = 0.0057 %,
#                        peak torque = 17.281 N m, e3 RMS 0.000618 rad, TV(u) 5-30 s 245.4
#   nominal disturbance: not settled, overshoot 1.379 %, peak 17.393 N m, e3 RMS 0.0132 rad
#                        (these low gains are not robust to the nominal d_m, d_l)
# Gain analysis: sliding dynamics a = 5.578 > b = 0.0701 (slowest decay 0.541 1/s);
# boundary-layer ratio 0.0215 < 2. The observer still violates Lemma 3 (the paper's gains).
/**:
  ros__parameters:
    model: fjm
    rate: 1000.0          # [Hz], dt = 1 ms (SPEC §3)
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
    eta: [0.55, 0.21, 0.44, 0.65]
    mu: [0.2, 0.88, 0.12, 0.28]
    w_bar: [0.3, 0.5]     # the paper's duplicated "eta1 = 0.3" read as w_bar1
    gamma: [0.1, 0.1]     # not given by the paper (ours)
    r_amplitude: [0.1, 0.05]
    initial_estimate: [0.0, 0.0, 0.0, 0.0]
/**/controller:
  ros__parameters:
    type: pbhsmc
    sigma: tanh
    reference: feedforward
    c: [2.786, 0.6461]
    lambda: [2.002, 0.1085]
    alpha: 0.6475
    beta: 1.108
    k1: 2.984
    k2: 0.3294            # searched (the paper gives no k2)
    phi: 0.1              # boundary layer, not given by the paper (ours)
    effort_limit: 0.0     # 0 = no clamp
    watchdog_timeout: 0.1
