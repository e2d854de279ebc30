# The paper's proposed scheme with saturation potentials (Eqs. 44-45, case form; SPEC §1.3).
# Gains exactly as printed; k2, phi, gamma are ours (SPEC §1.3).
# Note: these observer gains violate the paper's own Lemma 3 (mu2 > mu1*eta1, mu4 > mu3*eta3):
# they are shipped as the paper's defaults and the violation is reported at start-up.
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
    sigma: saturation
    reference: feedforward
    c: [4.5, 5.0]
    lambda: [0.47, 0.15]
    alpha: 7.2
    beta: 3.8
    k1: 1.15
    k2: 1.0               # not given by the paper (ours)
    phi: 0.1              # boundary layer, not given by the paper (ours)
    effort_limit: 0.0     # 0 = no clamp
    watchdog_timeout: 0.1
