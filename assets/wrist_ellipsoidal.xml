<!--
  Forearm-hand with the ellipsoidal wrist joint (Wang, Gupta & Barry, DSCC 2020), default parameters of
  Eq. 32. Bodies and joints:
    centre   slides x, y, z: the ellipsoid centre q_d (paper Eq. 9), at (0, 0, c0) at neutral
    hand     hinges twist (z), fe (y), rud (x): R = Rz(θz) Ry(q1) Rx(q2), the paper's Eq. 1 angles
    swing    hinges x, y, x with x3 = x1 and welded to the hand: Rx(a) Ry(b) Rx(a) is a rotation whose
             quaternion has no z component (Eq. 5, no twist), and is regular at neutral
  Exoskeleton torques act on q1, q2 through the fixed tendons fe_angle, rud_angle (generalized torques).
-->
<mujoco model="wrist_ellipsoidal">
  <include file="wrist_common.xml"/>

  <worldbody>
    <body name="centre" childclass="wrist" pos="0 0 0.02">
      <joint name="centre_x" class="slide" axis="1 0 0"/>
      <joint name="centre_y" class="slide" axis="0 1 0"/>
      <joint name="centre_z" class="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="0.01" diaginertia="1e-9 1e-9 1e-9"/>
      <body name="hand">
        <joint name="twist" class="hinge" axis="0 0 1"/>
        <joint name="fe" class="hinge" axis="0 1 0"/>
        <joint name="rud" class="hinge" axis="1 0 0"/>
        <inertial pos="0 0 0.10344827586206898" mass="0.87" fullinertia="0.002379655172413793 0.0023896551724137925 0.00134 0 0 0"/>
        <geom name="carpal_ellipsoid" type="ellipsoid" size="0.02 0.03 0.02" material="carpal"/>
        <geom name="palm" class="bone" type="box" pos="0 0 0.1" size="0.012 0.04 0.08"/>
        <site name="focus_pos" class="rod" pos="0 0.022360679774997897 0"/>
        <site name="focus_neg" class="rod" pos="0 -0.022360679774997897 0"/>
      </body>
      <body name="swing">
        <joint name="swing_a" class="coincident_hinge" axis="1 0 0"/>
        <joint name="swing_b" class="coincident_hinge" axis="0 1 0"/>
        <joint name="swing_a3" class="coincident_hinge" axis="1 0 0"/>
        <inertial pos="0 0 0.1" mass="0.1" fullinertia="0.000295 0.00029 0.00015 0 0 0"/>
      </body>
    </body>
  </worldbody>

  <equality>
    <joint name="no_twist" class="wrist" joint1="swing_a3" joint2="swing_a" polycoef="0 1 0 0 0"/>
    <weld name="swing_to_hand" class="wrist" body1="hand" body2="swing"/>
  </equality>

  <tendon>
    <fixed name="fe_angle"><joint joint="fe" coef="1"/></fixed>
    <fixed name="rud_angle"><joint joint="rud" coef="1"/></fixed>
  </tendon>

  <actuator>
    <motor name="fe_motor" tendon="fe_angle"/>
    <motor name="rud_motor" tendon="rud_angle"/>
    <motor name="fe_muscle" tendon="fe_angle"/>
    <motor name="rud_muscle" tendon="rud_angle"/>
  </actuator>
</mujoco>
