# Robust gains for usv_pbhsmc's scheme, found by CMA-ES (ums-control tune):
#   ums-control tune START.yaml --generations 36 --seed 2 --sigma0 0.5 --screen-duration 100 --screen-seeds 6 --seeds 100 --confirm 4 --workers 2 --out OUT --write usv_tuned.yaml
#   START.yaml: this file as of commit 5996d4f with alpha 0.0124, c[0] 64, lambda[0] 1, the best point of two sweeps of it over alpha, c[0] and lambda[0] (docs/studies.md); the search's c bounds widened to 1000.
#   36 generations x 11 candidates, seed 2, 383 simulated, 13 pruned by the SPEC §5 checks; screening 100 s, confirmation 100 s; 17 min on dask LocalCluster (2 worker processes).
# Objective: the worst case over every run of every condition of the largest target ratio (<= 1 meets every target).
# Targets: final position error <= 0.1 m under the uniform disturbance, seeds 0-99; peak |tau_u| <= 1000 N, peak |tau_r| <= 500 N m; rho < 1 at 50 Hz odometry.
# Worst case over the seeds (100 s, dt = 1 ms):
#   worst final position error = 0.2921 m
#   worst peak tau_u = 2559.5 N
#   worst peak tau_r = 705.3 N m
# Gain analysis: rho at 50 Hz = 0.059 (S1), 0.074 (S2) (< 1); singular horizon z1 = beta/alpha = 619.7 m (>= 286.8).
# Result: worst-case target ratio 2.921, binding position in 'uniform disturbance, seeds 0-99': NOT every target met.
# Caution (docs/studies.md): the final error is small at 100 s by a cancellation, not by convergence (the loop rests on a curve of equilibria); worst over seeds 0-99: 1.06 m at 150 s, 1.80 m at 200 s.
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
    k2: 2.942
    k3: 0.05308
    k4: 2.846
    phi: 0.06207
    effort_limit: [0.0, 0.0]
    watchdog_timeout: 0.1
