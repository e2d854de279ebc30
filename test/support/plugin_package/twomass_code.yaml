# The two-mass benchmark of config/twomass_pbsmo_pbhsmc.yaml (its sources, numbers and gains)
# as a Python plug-in: `model: twomass_code` names the system that the installed package
# ums-twomass-code registers under the entry-point group ums_control.systems
# (test/support/plugin_package/ums_twomass_code.py). The file has no system block: the code
# gives the constants k, m1, m2, their nominal values, f1, g, f2 and the references;
# everything else is a class1 file's (docs/systems.md "Systems that need code").
/**:
  ros__parameters:
    model: twomass_code
    rate: 1000.0
/**/plant:
  ros__parameters:
    mode: lockstep
    duration: 30.0
    disturbance: none
    disturbance_scale: 1.0
    seed: 0
    initial_state: [0.0, 0.0, 0.0, 0.0]
    command_timeout: 0.05
    true_values: [1.0, 1.0, 1.0]
    d1: "0"
    d2: "0.1*sin(2*t)/m2"
    joint_names: [mass1, mass2]
/**/observer:
  ros__parameters:
    type: pbsmo
    eta: [3.488, 78.75, 0.908, 20.81]
    mu: [0.4719, 0.8696, 0.2568, 0.02837]
    w_bar: [0.2251, 1.125]
    gamma: [0.1, 0.1]
    r_amplitude: [0.1, 0.05]
    initial_estimate: [0.0, 0.0, 0.0, 0.0]
/**/controller:
  ros__parameters:
    type: pbhsmc
    sigma: tanh
    reference: feedforward
    c: [1.464, 0.1149]
    lambda: [1.339, 0.1667]
    alpha: 0.9855
    beta: 1.763
    k1: 0.01014
    k2: 1.0
    phi: 1.257
    effort_limit: 0.0
    watchdog_timeout: 0.1
