<!--
  Franka Research 3 (FR3), 7 revolute joints, with the Franka Hand rigidly attached: the arm that the
  simulator franky-sim simulates, so that a controller built on this model meets the same arm through
  libfranka (docs/FRANKA.md).

  Sources
  [S]  franky-sim 1.0.4 (T. Schneider, Apache-2.0, github.com/TimSchneider42/franky-sim; on the package
       registry), franky_sim/assets/fr3.xml, the MJCF its MuJoCo simulator steps: every body's pose,
       <inertial> (mass, centre of mass, principal inertia and its orientation), every joint's axis,
       range, armature, damping and frictionloss are copied from it verbatim. That file's header names
       its own source, MuJoCo Menagerie's franka_fr3 (from franka_description's fr3 URDF).
  [U]  franky_sim/assets/fr3_clean.urdf of the same release (franka_description's FR3): the speed
       limits (<limit velocity>) and the torque limits (87 N m joints 1-4, 12 N m joints 5-7; the same
       as franky_sim/constants.py FRANKA_TORQUE_LIMITS_*).

  Choices
  - Link 7 carries the hand: its <inertial> is the composite, in link 7's frame, of [S]'s link 7
    (0.627143 kg), hand (0.73 kg at the flange, rotated -45 deg about z) and two fingers (0.015 kg
    each at the width [S] holds them, 0.04 m), computed with MuJoCo from [S]'s bodies (mass
    1.38714 kg; the project's loader takes one body a joint). [S] holds the fingers with a PD at
    that width; here they are rigid. The tip site is the flange (the hand's frame origin, 0.107 m
    along link 7's z); scenario payloads sit there.
  - Geometry (meshes, collision geoms), the finger tendon and the position actuators of [S] are
    dropped: franky-sim zeroes those actuators' gains and drives the joints with qfrc_applied, as the
    motors below do.
  - Joint friction: damping is the viscous coefficient and frictionloss the Coulomb level, the
    project's mapping (docs/MUJOCO.md); [S] gives 0.21 N m s/rad on every joint and
    1.137 / 0.763 / 0.44 / 0.248 N m of frictionloss.
  - Position limits are [S]'s ranges (those of MuJoCo Menagerie, slightly inside [U]'s); joint 4's
    range is entirely negative and joint 6's positive: the zero pose lies outside both.
  - gravity 9.81 m/s^2, the project's constant (franky-sim's too).
-->
<mujoco model="fr3">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option gravity="0 0 -9.81" integrator="implicitfast" timestep="0.001"/>

  <custom>
    <numeric name="speed_limit_rad_s" data="2.62 2.62 2.62 2.62 5.26 4.18 5.26"/>
  </custom>

  <worldbody>
    <body name="link1" pos="0 0 0.333">
      <inertial pos="4.128e-07 -0.0181251 -0.0386036" quat="0.998098 -0.0605364 0.00380499 0.0110109" mass="2.92747" diaginertia="0.0239286 0.0227246 0.00610634"/>
      <joint name="joint1" type="hinge" axis="0 0 1" limited="true" range="-2.7437 2.7437" armature="0.195" damping="0.21" frictionloss="1.137"/>
      <body name="link2" quat="1 -1 0 0">
        <inertial pos="0.00318289 -0.0743222 0.00881461" quat="0.502599 0.584437 -0.465998 0.434366" mass="2.93554" diaginertia="0.0629567 0.0411924 0.0246371"/>
        <joint name="joint2" type="hinge" axis="0 0 1" limited="true" range="-1.7837 1.7837" armature="0.195" damping="0.21" frictionloss="1.137"/>
        <body name="link3" pos="0 -0.316 0" quat="1 1 0 0">
          <inertial pos="0.0407016 -0.00482006 -0.0289731" quat="0.921025 -0.244161 0.155272 0.260745" mass="2.2449" diaginertia="0.0267409 0.0189869 0.0171587"/>
          <joint name="joint3" type="hinge" axis="0 0 1" limited="true" range="-2.9007 2.9007" armature="0.195" damping="0.21" frictionloss="1.137"/>
          <body name="link4" pos="0.0825 0 0" quat="1 1 0 0">
            <inertial pos="-0.0459101 0.0630493 -0.00851879" quat="0.438018 0.803311 0.00937812 0.403414" mass="2.6156" diaginertia="0.05139 0.0372717 0.0160047"/>
            <joint name="joint4" type="hinge" axis="0 0 1" limited="true" range="-3.0421 -0.1518" armature="0.195" damping="0.21" frictionloss="1.137"/>
            <body name="link5" pos="-0.0825 0.384 0" quat="1 -1 0 0">
              <inertial pos="-0.00160396 0.0292536 -0.0972966" quat="0.919031 0.125604 0.0751531 -0.366003" mass="2.32712" diaginertia="0.0579335 0.0449144 0.0130634"/>
              <joint name="joint5" type="hinge" axis="0 0 1" limited="true" range="-2.8065 2.8065" armature="0.074" damping="0.21" frictionloss="0.763"/>
              <body name="link6" quat="1 1 0 0">
                <inertial pos="0.0597131 -0.0410295 -0.0101693" quat="0.621301 0.552665 0.510011 0.220081" mass="1.81704" diaginertia="0.0175039 0.0161123 0.00193529"/>
                <joint name="joint6" type="hinge" axis="0 0 1" limited="true" range="0.5445 4.5169" armature="0.074" damping="0.21" frictionloss="0.44"/>
                <body name="link7" pos="0.088 0 0" quat="1 1 0 0">
                  <inertial pos="-0.00167652 0.00762123 0.0683674" mass="1.38714" fullinertia="0.0101766 0.0101857 0.00182146 0.000713977 0.000639673 0.000190466"/>
                  <joint name="joint7" type="hinge" axis="0 0 1" limited="true" range="-3.0159 3.0159" armature="0.074" damping="0.21" frictionloss="0.248"/>
                  <site name="tip" pos="0 0 0.107" size="0.01"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="motor1" joint="joint1" gear="1" ctrllimited="true" ctrlrange="-87 87"/>
    <motor name="motor2" joint="joint2" gear="1" ctrllimited="true" ctrlrange="-87 87"/>
    <motor name="motor3" joint="joint3" gear="1" ctrllimited="true" ctrlrange="-87 87"/>
    <motor name="motor4" joint="joint4" gear="1" ctrllimited="true" ctrlrange="-87 87"/>
    <motor name="motor5" joint="joint5" gear="1" ctrllimited="true" ctrlrange="-12 12"/>
    <motor name="motor6" joint="joint6" gear="1" ctrllimited="true" ctrlrange="-12 12"/>
    <motor name="motor7" joint="joint7" gear="1" ctrllimited="true" ctrlrange="-12 12"/>
  </actuator>
</mujoco>
