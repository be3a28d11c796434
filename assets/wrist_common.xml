<!--
  Shared by every wrist model in this folder (included, not loaded on its own): compiler and physics
  options, default classes, materials, the fixed forearm and the two focal rods that realise the
  ellipsoid-contact constraints (Eqs. 9-11 of the ellipsoidal-joint paper).

  Frame: the MuJoCo world frame is the paper's fixed frame. Origin at the contact point O, z along the
  forearm (distal), y the FE axis, x the RUD axis; forearm horizontal, palm down, so gravity is -x.
  Numbers for the default parameters (Eq. 32: c0 = 2 cm, kc = 1.5); wrist_gym rewrites every
  parameter-dependent value through mujoco.MjSpec (wrist_gym/model.py), and a test checks that the
  file and the builder agree.
-->
<mujoco>
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="-9.81 0 0" jacobian="dense">
    <flag contact="disable"/>
  </option>

  <visual>
    <global azimuth="90" elevation="-15" offwidth="640" offheight="480"/>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3"/>
  </visual>

  <asset>
    <material name="skin" rgba="0.87 0.72 0.62 1"/>
    <material name="carpal" rgba="0.95 0.92 0.80 0.6"/>
    <material name="rod" rgba="0.2 0.4 0.8 1"/>
    <material name="marker" rgba="0.9 0.2 0.2 1"/>
  </asset>

  <default>
    <default class="wrist">
      <geom contype="0" conaffinity="0" group="1"/>
      <joint damping="0" armature="0" limited="false"/>
      <equality solref="0.002 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
      <default class="slide">
        <joint type="slide"/>
      </default>
      <default class="hinge">
        <joint type="hinge"/>
      </default>
      <!-- Hinges whose axes coincide at neutral (x-y-x, y-x-y-x chains) need a little armature, or the
           joint-space inertia is singular there. 1e-5 kg·m² holds the no-twist weld within 1e-4 and the dynamics within 0.005 deg of the reduced model. -->
      <default class="coincident_hinge">
        <joint type="hinge" armature="1e-5"/>
      </default>
      <default class="bone">
        <geom material="skin"/>
      </default>
      <default class="rod">
        <geom type="capsule" size="0.0015" material="rod" group="2"/>
        <site size="0.003" material="marker" group="2"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light name="top" pos="0.5 0 0.05" dir="-1 0 0"/>
    <camera name="side" pos="0.02 0.45 0.06" xyaxes="0 0 1 1 0 0"/>
    <site name="contact_point" class="rod" pos="0 0 0"/>
    <geom name="forearm" class="bone" type="capsule" fromto="0 0 -0.26 0 0 -0.035" size="0.03"/>

    <!-- Focal rods: telescopic rods from the contact point O to the ellipsoid's foci F+ and F- (on hand y).
         |OF+| + |OF-| = 2 cb keeps O on the spheroid; mirror-coupled gimbal angles keep the surface
         normal at O (the bisector of F+ O F-) along the fixed z axis. Each rod carries a point mass on its
         focus, subtracted from the hand's inertial, so the total inertia is exactly the hand's. -->
    <body name="focal_rod_pos" childclass="wrist">
      <joint name="focal_rod_pos_x" class="hinge" axis="1 0 0"/>
      <joint name="focal_rod_pos_y" class="hinge" axis="0 1 0"/>
      <joint name="focal_rod_pos_slide" class="slide" axis="0 0.7453559924999299 0.6666666666666666"/>
      <inertial pos="0 0.022360679774997897 0.02" mass="0.01" diaginertia="1e-9 1e-9 1e-9"/>
      <geom name="focal_rod_pos" class="rod" fromto="0 0 0 0 0.022360679774997897 0.02"/>
      <site name="rod_tip_pos" class="rod" pos="0 0.022360679774997897 0.02"/>
    </body>
    <body name="focal_rod_neg" childclass="wrist">
      <joint name="focal_rod_neg_x" class="hinge" axis="1 0 0"/>
      <joint name="focal_rod_neg_y" class="hinge" axis="0 1 0"/>
      <joint name="focal_rod_neg_slide" class="slide" axis="0 -0.7453559924999299 0.6666666666666666"/>
      <inertial pos="0 -0.022360679774997897 0.02" mass="0.01" diaginertia="1e-9 1e-9 1e-9"/>
      <geom name="focal_rod_neg" class="rod" fromto="0 0 0 0 -0.022360679774997897 0.02"/>
      <site name="rod_tip_neg" class="rod" pos="0 -0.022360679774997897 0.02"/>
    </body>
  </worldbody>

  <equality>
    <connect name="focus_pos" class="wrist" site1="rod_tip_pos" site2="focus_pos"/>
    <connect name="focus_neg" class="wrist" site1="rod_tip_neg" site2="focus_neg"/>
    <!-- Mirror coupling (rotation by pi about z): equal and opposite gimbal angles, lengths summing to 2 cb. -->
    <joint name="mirror_x" class="wrist" joint1="focal_rod_neg_x" joint2="focal_rod_pos_x" polycoef="0 -1 0 0 0"/>
    <joint name="mirror_y" class="wrist" joint1="focal_rod_neg_y" joint2="focal_rod_pos_y" polycoef="0 -1 0 0 0"/>
    <joint name="mirror_length" class="wrist" joint1="focal_rod_neg_slide" joint2="focal_rod_pos_slide" polycoef="0 -1 0 0 0"/>
  </equality>
</mujoco>
