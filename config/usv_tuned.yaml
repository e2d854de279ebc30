# Robust gains for usv_pbhsmc's scheme, found by CMA-ES (ums-control tune):
#   ums-control tune usv_pbhsmc --generations 80 --seed 1 --screen-seeds 6 --workers 1 --out /tmp/tus --write /tmp/tus/usv_tuned.yaml
#   80 generations x 11 candidates, seed 1, 865 simulated, 15 pruned by the SPEC §5 checks; screening 40 s, confirmation 100 s; 34 min on dask LocalCluster (1 worker processes).
# Objective: the worst case over every run of every condition of the largest target ratio (<= 1 meets every target).
# Targets: final position error <= 0.1 m under the uniform disturbance, seeds 0-99; peak |tau_u| <= 1000 N, peak |tau_r| <= 500 N m; rho < 1 at 50 Hz odometry.
# Worst case over the seeds (100 s, dt = 1 ms):
#   worst final position error = 1.5098 m
#   worst peak tau_u = 2777.2 N
#   worst peak tau_r = 631.0 N m
# Gain analysis: rho at 50 Hz = 0.0466 (S1), 0.0778 (S2) (< 1); singular horizon z1 = beta/alpha = 327.4 m (>= 286.8).
# Result: worst-case target ratio 15.1, binding position in 'uniform disturbance, seeds 0-99': NOT every target met.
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
    c: [0.2454, 3.411, 5.615]
    lambda: [13.35, 4.673, 1.547]
    alpha: 0.01096
    beta: 3.588
    k1: 0.0006495
    k2: 2.301
    k3: 0.01165
    k4: 3.345
    phi: 0.02131
    effort_limit: [0.0, 0.0]
    watchdog_timeout: 0.1
