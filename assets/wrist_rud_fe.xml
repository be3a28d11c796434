<!--
  Forearm-hand with a universal-joint wrist, first RUD then FE: R = Rx(q2) Ry(q1) (paper Eq. 3), keeping
  the ellipsoid-contact translation of the ellipsoidal model (paper Sec. 4.2).
-->
<mujoco model="wrist_rud_fe">
  <include file="wrist_common.xml"/>

  <worldbody>
    <body name="centre" childclass="wrist" pos="0 0 0.02">
      <joint name="centre_x" class="slide" axis="1 0 0"/>
      <joint name="centre_y" class="slide" axis="0 1 0"/>
      <joint name="centre_z" class="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="0.01" diaginertia="1e-9 1e-9 1e-9"/>
      <body name="hand">
        <joint name="rud" class="hinge" axis="1 0 0"/>
        <joint name="fe" class="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0.10309278350515465" mass="0.97" fullinertia="0.002680721649484536 0.0026907216494845357 0.00149 0 0 0"/>
        <geom name="carpal_ellipsoid" type="ellipsoid" size="0.02 0.03 0.02" material="carpal"/>
        <geom name="palm" class="bone" type="box" pos="0 0 0.1" size="0.012 0.04 0.08"/>
        <site name="focus_pos" class="rod" pos="0 0.022360679774997897 0"/>
        <site name="focus_neg" class="rod" pos="0 -0.022360679774997897 0"/>
      </body>
    </body>
  </worldbody>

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
