# EXTENSION (not in the paper): the integral sliding surface of docs/design.md §1.5 on the
# paper's FJM scheme (fjm_pbsmo_pbhsmc.yaml: PBSMO + PBHSMC, same model, observer, run).
#   s2 = e4 + sigma2(e3) + k_i z, dz/dt = e3 (conditional integration under effort_limit,
#   |k_i z| <= integral_limit); k_i = 0 is the paper's law.
# Controller gains are ours, not the paper's (docs/notes/integral-search.md): with the paper's
# k1 + k2 = 2.15 the switching term holds at most J (k1 + k2) = 1.1 N m, S stays outside the
# boundary layer under a 20 % model error and z cannot act. Linear surfaces placed so that the
# sliding dynamics with the integral are (s + 4)^4 at a 0.5 rad hold (alpha = 1, beta = 16.48,
# c = [16, 0.4643]); k1 = k2 = 10, phi = 1 (rho = 0.02); effort clamp 25 N m; k_i and
# integral_limit from a 2 x 2 grid around the pole-placed k_i = 3.107 (0.3, 1.0 x 0, 0.1).
# Measured (ums-control tune config/fjm_integral.yaml --evaluate --workers 0 -q; 30 s, dt = 1 ms):
#   condition            settling [s]  overshoot [%]  peak |u| [N m]  e3 RMS [rad]
#   no disturbance       3.398         2.521          25              0.007271
#   nominal disturbance  3.629         1.378          25              0.01169
#   plant K x0.8         not settled   0.509          25              0.03063
#   plant K x1.2         not settled   5.527          25              0.02892
#   plant m x0.8         not settled   1019           25              7.617 (diverges)
#   plant m x1.2         not settled   0              25              0.2141
#   plant J x0.8         2.753         2.062          25              0.006591
#   plant J x1.2         3.74          3.202          25              0.008287
# Result: NOT the targets of issue 24 (settling <= 1.5 s, overshoot <= 0.5 %, peak |u| <= 25 N m
# in all 8 conditions): worst-case target ratio 1.077e4, binding settling in 'plant m x0.8'. The
# integrator removes a constant offset (a hold: test/core/test_integral.py) but not the
# time-varying error of a model error along the paper's moving reference.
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
    eta: [0.55, 0.21, 0.44, 0.65]
    mu: [0.2, 0.88, 0.12, 0.28]
    w_bar: [0.3, 0.5]
    gamma: [0.1, 0.1]
    r_amplitude: [0.1, 0.05]
    initial_estimate: [0.0, 0.0, 0.0, 0.0]
/**/controller:
  ros__parameters:
    type: pbhsmc
    sigma: linear
    reference: feedforward
    c: [16.0, 0.4643]     # ours (pole placement, see above)
    lambda: [0.47, 0.15]  # unused by linear surfaces
    alpha: 1.0
    beta: 16.48
    k1: 10.0
    k2: 10.0
    phi: 1.0
    effort_limit: 25.0    # [N m] clamp; also the anti-windup's limit
    integral_gain: 0.3    # [1/s^2] extension (not in the paper), docs/design.md §1.5
    integral_limit: 0.1   # [rad/s] clamp of |k_i z|
    watchdog_timeout: 0.1
