<!--
  Single-link flexible-joint manipulator (FJM), Sec. 5.1 of the paper, Eq. 48:

    J q''_m + B_m q'_m + K (q_m - q_l) = u + d_m
    I q''_l + K (q_l - q_m) + m g L sin q_l = d_l

  Two hinges about the world y axis at the origin, coupled only by a spring:
  * joint "motor": the rotor; armature = J (the rotor's inertia about its axis),
    damping = B_m; the actuator "u" applies the motor torque (gear 1, no limits).
  * joint "link": a point mass m at distance L below the axis (q_l = 0 hangs down,
    so gravity gives -m g L sin q_l); the link's own inertia about its centre of mass
    is I - m L^2 (I = I_c + m L^2, parallel-axis theorem).
  * fixed tendon "spring": length q_m - q_l (coefficients +1, -1), stiffness K,
    rest length 0: the torque K (q_l - q_m) on the motor and K (q_m - q_l) on the link.

  The values below are Table 1's (L = 1 m, I = 2 kg m^2, m = 2 kg, K = 10 N m/rad,
  B_m = 0.5 N m s/rad, J = 0.5 kg m^2, g = 9.81 m/s^2), so I - m L^2 = 0.
  MuJoCo's compiler wants every moving body's mass and inertia > 1e-15, hence the
  1e-9 placeholders; ums_control.core.mujoco_fjm overwrites every one of these
  numbers on the loaded MjModel from the scenario (the rotor's inertia becomes 0,
  the link's inertia about the axis I - m L^2), so the model is Eq. 48 exactly.
  Geoms are for viewing only: no mass (explicit inertials) and no contacts.
-->
<mujoco model="ums_control_fjm">
  <compiler angle="radian" inertiafromgeom="false" balanceinertia="false"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable" autoreset="disable"/>
  </option>

  <default>
    <geom contype="0" conaffinity="0"/>
  </default>

  <worldbody>
    <body name="rotor">
      <joint name="motor" type="hinge" axis="0 1 0" armature="0.5" damping="0.5"/>
      <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-9 1e-9 1e-9"/>
      <geom name="rotor" type="cylinder" size="0.15 0.05" pos="0 -0.1 0" euler="1.5708 0 0"
            rgba="0.3 0.3 0.35 1"/>
      <geom name="rotor_mark" type="box" size="0.02 0.01 0.14" pos="0 -0.16 -0.07"
            rgba="0.9 0.6 0.1 1"/>
    </body>
    <body name="link">
      <joint name="link" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 -1" mass="2" diaginertia="1e-9 1e-9 1e-9"/>
      <geom name="link" type="capsule" fromto="0 0.05 0 0 0.05 -2" size="0.03"
            rgba="0.2 0.45 0.8 1"/>
      <geom name="mass" type="sphere" size="0.08" pos="0 0.05 -1" rgba="0.8 0.2 0.2 1"/>
    </body>
  </worldbody>

  <tendon>
    <fixed name="spring" stiffness="10" springlength="0">
      <joint joint="motor" coef="1"/>
      <joint joint="link" coef="-1"/>
    </fixed>
  </tendon>

  <actuator>
    <motor name="u" joint="motor" gear="1" ctrllimited="false"/>
  </actuator>
</mujoco>
