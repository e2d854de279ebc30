# EXTENSION (not in the paper): the ACC robust control benchmark (Wie & Bernstein,
# "Benchmark problems for robust control design", J. Guidance Control Dyn. 15(5), 1992),
# problem 1, with the class-(1) disturbance observer and its compensation of
# docs/design.md §9.2 (the PBSMO plus d1_hat, d2_hat: d_hat' = l (output error), an
# extended state observer; d_hat cancelled in the PBHSMC's equivalent control, x1d solving
# f2(x1d, x3d) + d2_hat = x3d'', x2d moved by the low-passed rate of d2_hat). Two masses on
# a frictionless line joined by a spring, the force u on mass 1, the position of mass 2 to
# regulate (non-colocated), as twomass_pbsmo_pbhsmc.yaml writes it in Eq. 1:
#   f1 = k (x3 - x1)/m1,  g = 1/m1,  f2 = k (x1 - x3)/m2,  m1 = m2 = 1 kg, nominal k = 1 N/m.
# The benchmark's scenario: x3d = 0 and a unit impulse on mass 2 at t = 0, i.e. x4(0) = 1 m/s
# (unknown to the observer: x_hat(0) = 0); targets (system.targets): |x3| <= 0.1 m after
# 15 s and |u| <= 1 N (a clamp here), for k in {0.5, 1, 1.25, 2}; stable for every k in
# [0.5, 2]. The true k is plant.true_values[0] (observer and controller keep k = 1).
# NOTE: our observer measures both positions, x1 and x3 (Eq. 3); the benchmark measures
# mass 2 only. Every gain below is ours.
# Found by a random search on the batch kernel, then a local refinement (docs/notes/
# disturbance-observer-class1.md, by hand: 320 + 240 candidates, each at k = 0.5, 1, 1.25, 2),
# the best rounded: observer (s + w)^3 per channel, w = 30 rad/s, r = 0, mu = 1e-6 (with the
# FJM's 1e-3, u alternated +-0.0018 N sample to sample after settling); linear surfaces;
# rate low-pass 40 rad/s.
# Measured (ums-control sweep config/twomass_robust.yaml --vary "plant.k=[0.5,1,1.25,2]"
# --design grid --workers 0 --out out/twomass_acc --no-figures; 30 s, dt = 1 ms):
#   k [N/m]   settling into +-0.1 m [s]   peak |u| [N]   max |x3| over [15, 30] s [m]
#   0.5       4.731                       1 (clamp)      6.0e-3
#   1         4.775                       1 (clamp)      1.0e-4
#   1.25      4.706                       1 (clamp)      5.8e-5
#   2         4.844                       1 (clamp)      8.7e-5
# Every k in [0.5, 2] (--vary plant.k=0.5:2 --design grid --points 31): settled by 4.844 s,
# |x3| <= 0.0014 m over [20, 30] s; the sampled loop linearised at 0 (mu = 0) is stable for
# k in (0.2856, 4.0720) (docs/notes/disturbance-observer-class1.md). check-gains: PASS (the
# observer's (s + 30)^3: Euler radius 0.97; the sliding dynamics on the nominal model,
# slowest decay 0.657 1/s: docs/design.md §9.2 says why that applies with d_hat).
# ums-control tune config/twomass_robust.yaml --evaluate (k, m1, m2 +-20 %, the nominal
# disturbance 0.1 sin 2t N on mass 2): every target met, settling <= 5.116 s.
# For comparison, twomass_pbsmo_pbhsmc.yaml's gains on the same impulse (its x3d set to 0):
# settling 18.60 / 5.28 / 8.57 / 4.35 s at k = 0.5 / 1 / 1.25 / 2, peak |u| 0.66-0.99 N:
# misses 15 s at k = 0.5. Not measured: noise (l = 2.7e4 passes it into d_hat), delays.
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
      x3d: "0"
      x1d: ""
      state_units: [m, m/s, m, m/s]
      effort_unit: "N"   # quoted: ROS 2 reads an unquoted N as the boolean false
      targets:           # the ACC benchmark's (Wie & Bernstein 1992)
        settling_time: 15.0   # |x3| <= 0.1 m after 15 s
        settling_band: 0.1    # [m] the benchmark's band
        overshoot: 20.0       # not scored: undefined for an impulse from x3(0) = 0
        peak_effort: 1.0      # |u| <= 1 N
        effort_tv_rate: 10.0  # ours: chattering preference above 10 N/s
/**/plant:
  ros__parameters:
    mode: lockstep
    duration: 30.0
    disturbance: none
    disturbance_scale: 1.0
    seed: 0
    initial_state: [0.0, 0.0, 0.0, 1.0]   # the unit impulse on mass 2: x4(0) = 1/m2
    command_timeout: 0.05
    true_values: [1.0, 1.0, 1.0]
    d1: "0"
    d2: "0.1*sin(2*t)/m2"
    joint_names: [mass1, mass2]
/**/observer:
  ros__parameters:
    type: pbsmo
    eta: [90.0, 2700.0, 90.0, 2700.0]      # ours: 3w, 3w^2, w = 30 rad/s
    mu: [1.0e-6, 1.0e-6, 1.0e-6, 1.0e-6]   # ours: small (docs/design.md §1.6, §9.2)
    w_bar: [0.3, 0.5]
    gamma: [0.1, 0.1]
    r_amplitude: [0.0, 0.0]                # ours: r would bias d_hat by mu r
    disturbance_gain: [27000.0, 27000.0]   # extension (not in the paper): l = w^3
    initial_estimate: [0.0, 0.0, 0.0, 0.0]
/**/controller:
  ros__parameters:
    type: pbhsmc
    sigma: linear
    reference: feedforward
    c: [2.4, 0.01]
    lambda: [0.47, 0.15]
    alpha: 1.0
    beta: 2.66
    k1: 0.47
    k2: 0.47
    phi: 0.13
    effort_limit: 1.0     # [N] the benchmark's |u| <= 1 N, as a clamp
    disturbance_compensation: true  # extension (not in the paper), docs/design.md §9.2
    disturbance_rate_filter: 40.0   # [rad/s] extension: low-pass on the rate of d2_hat
    watchdog_timeout: 0.1
