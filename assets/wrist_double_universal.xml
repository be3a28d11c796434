<!--
  Forearm-hand with two serial universal joints (radiocarpal and midcarpal rows sharing the motion
  equally): R = Ry(q1/2) Rx(q2/2) Ry(q1/2) Rx(q2/2) (paper Eq. 4), keeping the ellipsoid-contact
  translation (paper Sec. 4.2). q1 = fe_rc + fe_mc, q2 = rud_rc + rud_mc (the fixed tendons).
-->
<mujoco model="wrist_double_universal">
  <include file="wrist_common.xml"/>

  <worldbody>
    <body name="centre" childclass="wrist" pos="0 0 0.02">
      <joint name="centre_x" class="slide" axis="1 0 0"/>
      <joint name="centre_y" class="slide" axis="0 1 0"/>
      <joint name="centre_z" class="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="0.01" diaginertia="1e-9 1e-9 1e-9"/>
      <body name="hand">
        <joint name="fe_rc" class="coincident_hinge" axis="0 1 0"/>
        <joint name="rud_rc" class="coincident_hinge" axis="1 0 0"/>
        <joint name="fe_mc" class="coincident_hinge" axis="0 1 0"/>
        <joint name="rud_mc" class="coincident_hinge" axis="1 0 0"/>
        <inertial pos="0 0 0.10309278350515465" mass="0.97" fullinertia="0.0026757216494845363 0.002685721649484536 0.00149 0 0 0"/>
        <geom name="carpal_ellipsoid" type="ellipsoid" size="0.02 0.03 0.02" material="carpal"/>
        <geom name="palm" class="bone" type="box" pos="0 0 0.1" size="0.012 0.04 0.08"/>
        <site name="focus_pos" class="rod" pos="0 0.022360679774997897 0"/>
        <site name="focus_neg" class="rod" pos="0 -0.022360679774997897 0"/>
      </body>
    </body>
  </worldbody>

  <equality>
    <joint name="fe_rows" class="wrist" joint1="fe_mc" joint2="fe_rc" polycoef="0 1 0 0 0"/>
    <joint name="rud_rows" class="wrist" joint1="rud_mc" joint2="rud_rc" polycoef="0 1 0 0 0"/>
  </equality>

  <tendon>
    <fixed name="fe_angle"><joint joint="fe_rc" coef="1"/><joint joint="fe_mc" coef="1"/></fixed>
    <fixed name="rud_angle"><joint joint="rud_rc" coef="1"/><joint joint="rud_mc" coef="1"/></fixed>
  </tendon>

  <actuator>
    <motor name="fe_motor" tendon="fe_angle"/>
    <motor name="rud_motor" tendon="rud_angle"/>
    <motor name="fe_muscle" tendon="fe_angle"/>
    <motor name="rud_muscle" tendon="rud_angle"/>
  </actuator>
</mujoco>
