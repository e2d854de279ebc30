# EXTENSION (not in the paper): ILOS guidance of the heading (docs/design.md §2.1) on the
# paper's vessel scheme (usv_pbhsmc.yaml: PBHSMC of Eqs. 54-61, full state, same plant and run).
# Controller gains: usv_tuned.yaml's (CMA-ES, see its header) with k2 = k4 = 20 (2.942, 2.846
# there) and an effort clamp of 1 kN / 500 N m (the targets' limits); guidance: Delta = 2 m,
# kappa = 0.05, omega = 3 rad/s, found by hand (docs/notes/usv-ilos.md).
# Measured (100 s, dt = 1 ms, the paper's uniform disturbance, seeds 0-999; 7 min each, one core):
#   ums-control montecarlo config/usv_robust.yaml --seeds 1000 --workers 0 --vary plant.m11=±20% --vary plant.m22=±20% --vary plant.m33=±20% --vary plant.d11=±20% --vary plant.d22=±20% --vary plant.d33=±20% --out OUT --no-figures -q
#     final position error: 97.6 % <= 0.1 m, p50 0.0280 m, p95 0.0848 m, worst 0.1281 m
#     peak |tau_u| = 1000 N, peak |tau_r| = 500 N m (the clamp, reached at the start: 2 m along-track error)
#   ums-control montecarlo config/usv_robust.yaml --seeds 1000 --workers 0 --out OUT --no-figures -q
#     final position error: 98.4 % <= 0.1 m, p50 0.0265 m, p95 0.0833 m, worst 0.1220 m; peaks as above
#   ums-control check-gains config/usv_robust.yaml --rate 50: PASS, rho = 0.400 (S1), 0.417 (S2) (< 2)
# Result: every target of issue 24 for this file met (>= 95 % of 1,000 seeds <= 0.1 m, worst <= 0.2 m,
# |tau_u| <= 1 kN, |tau_r| <= 500 N m, boundary layer held at 50 Hz); the effort peaks are the clamp.
# Caution: kappa = 0.05 is a slow integral (a constant sway current is rejected with kappa = 0.5 in
# test/core/test_usv_ilos.py; kappa = 0.3 here met 88 % only: a lightly damped sway-yaw oscillation
# when the true m11 is high and m22 low).
/**:
  ros__parameters:
    model: usv
    rate: 1000.0
    m11: 200.0
    m22: 250.0
    m33: 80.0
    d11: 70.0
    d22: 100.0
    d33: 50.0
    path_velocity: [1.0, 1.0]
/**/plant:
  ros__parameters:
    mode: lockstep
    duration: 100.0
    disturbance: uniform
    disturbance_scale: 1.0
    seed: 0
    initial_state: [2.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    command_timeout: 0.05
/**/controller:
  ros__parameters:
    type: pbhsmc
    sigma: tanh
    c: [71.23, 3.136, 5.665]
    lambda: [0.6887, 2.366, 2.03]
    alpha: 0.01038
    beta: 6.433
    k1: 0.0005121
    k2: 20.0
    k3: 0.05308
    k4: 20.0
    phi: 0.06207
    effort_limit: [1000.0, 500.0]
    watchdog_timeout: 0.1
    guidance: ilos        # extension (not in the paper): docs/design.md §2.1
    ilos_lookahead: 2.0   # [m]
    ilos_kappa: 0.05
    ilos_bandwidth: 3.0   # [rad/s]
