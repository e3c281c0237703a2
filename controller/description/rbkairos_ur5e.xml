<!--
  omnisurf robot description: an rbKairos-like omnidirectional base carrying a UR5e with a wrist
  force/torque sensor and a spinning brush tool.

  This file is the single source for kinematics (pinocchio loads it), physics (MuJoCo) and drawing
  (the console). Nothing else re-types link lengths.

  UR5e kinematics: UR's published DH table (d1 0.1625, a2 -0.425, a3 -0.3922, d4 0.1333,
  d5 0.0997, d6 0.0996 m; alpha pi/2, 0, 0, pi/2, -pi/2, 0), built so that each body frame is the
  DH frame i-1 rotated by the joint angle: joint values equal the DH thetas (UR's zero pose).
  UR5e inertial data: UR's published link masses (3.761, 8.058, 2.846, 1.37, 1.3, 0.365 kg) and
  centres of mass, converted from the DH link frames to these body frames; rotational inertias are
  solid-cylinder approximations of each link (UR does not publish them with the DH table).
  Limits: UR5e joint ranges +-2 pi (elbow +-pi, as ur_description restricts it), joint speed
  pi rad/s for every joint (ur_description joint_limits.yaml for the UR5e).

  Base: rbKairos-sized chassis (0.76 x 0.64 m footprint, 105 kg), planar joints base_x, base_y
  (world axes) and base_yaw, velocity driven. The arm is mounted on the top plate at 0.68 m,
  turned half a turn so that the stretched arm (UR zero pose) points forward (+x of base_link).

  Tool: spindle (1.0 kg, centre of mass 0.06 m out) with a dome brush pad (0.2 kg, radius 0.05 m,
  centre 0.11 m out); 1.2 kg in all with its centre of mass 0.0683 m from the flange along tool0 z.
  The contact-point frame is the pad's tip, 0.16 m from the flange. The pad rides on a sprung
  slide joint (pad_compression: 8 kN/m, 120 N s/m), the brush's compliance; kinematics locks it.
-->
<mujoco model="rbkairos_ur5e">
  <compiler angle="radian" autolimits="true"/>

  <custom>
    <!-- joint speed limits [rad/s] (UR5e) and base speed limits [m/s, rad/s] (Robotnik base driver) -->
    <numeric name="velocity_limit/shoulder_pan_joint" data="3.141592653589793"/>
    <numeric name="velocity_limit/shoulder_lift_joint" data="3.141592653589793"/>
    <numeric name="velocity_limit/elbow_joint" data="3.141592653589793"/>
    <numeric name="velocity_limit/wrist_1_joint" data="3.141592653589793"/>
    <numeric name="velocity_limit/wrist_2_joint" data="3.141592653589793"/>
    <numeric name="velocity_limit/wrist_3_joint" data="3.141592653589793"/>
    <numeric name="velocity_limit/base_x" data="1.5"/>
    <numeric name="velocity_limit/base_y" data="1.5"/>
    <numeric name="velocity_limit/base_yaw" data="3.0"/>
    <!-- joint acceleration limit of the UR's speedj servo [rad/s^2] and of the base [m/s^2] -->
    <numeric name="acceleration_limit/arm" data="15.0"/>
    <numeric name="acceleration_limit/base" data="3.0"/>
  </custom>

  <default>
    <default class="robot">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
      <default class="arm_joint">
        <joint armature="0.1" damping="0.5"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base_link" pos="0 0 0" childclass="robot">
      <joint name="base_x" type="slide" axis="1 0 0" damping="0"/>
      <joint name="base_y" type="slide" axis="0 1 0" damping="0"/>
      <joint name="base_yaw" type="hinge" axis="0 0 1" damping="0"/>
      <inertial pos="0 0 0.30" mass="105" diaginertia="4.5 6.6 8.6"/>
      <geom name="chassis" type="box" pos="0 0 0.40" size="0.38 0.32 0.24" rgba="0.85 0.85 0.82 1"/>
      <geom name="top_plate" type="box" pos="0 0 0.655" size="0.36 0.30 0.015" rgba="0.2 0.2 0.22 1"/>
      <geom name="wheel_fl" type="cylinder" pos="0.25 0.33 0.127" euler="1.5707963267948966 0 0" size="0.127 0.05" rgba="0.15 0.15 0.15 1"/>
      <geom name="wheel_fr" type="cylinder" pos="0.25 -0.33 0.127" euler="1.5707963267948966 0 0" size="0.127 0.05" rgba="0.15 0.15 0.15 1"/>
      <geom name="wheel_rl" type="cylinder" pos="-0.25 0.33 0.127" euler="1.5707963267948966 0 0" size="0.127 0.05" rgba="0.15 0.15 0.15 1"/>
      <geom name="wheel_rr" type="cylinder" pos="-0.25 -0.33 0.127" euler="1.5707963267948966 0 0" size="0.127 0.05" rgba="0.15 0.15 0.15 1"/>

      <body name="arm_mount" pos="0.22 0 0.67" quat="0 0 0 1">
        <site name="base" pos="0 0 0" size="0.01"/>
        <geom name="ur_base" type="cylinder" pos="0 0 0.03" size="0.075 0.03" rgba="0.25 0.45 0.75 1"/>

        <body name="shoulder_link" pos="0 0 0">
          <joint name="shoulder_pan_joint" class="arm_joint" axis="0 0 1" range="-6.283185307179586 6.283185307179586"/>
          <inertial pos="0 -0.00193 0.13689" mass="3.761" diaginertia="0.01044 0.01044 0.00677"/>
          <geom type="cylinder" pos="0 0 0.11" size="0.06 0.055" rgba="0.25 0.45 0.75 1"/>

          <body name="upper_arm_link" pos="0 0 0.1625" quat="0.7071067811865476 0.7071067811865476 0 0">
            <joint name="shoulder_lift_joint" class="arm_joint" axis="0 0 1" range="-6.283185307179586 6.283185307179586"/>
            <inertial pos="-0.2125 0 0.11336" mass="8.058" diaginertia="0.01175 0.12716 0.12716"/>
            <geom type="cylinder" pos="0 0 0.07" size="0.06 0.07" rgba="0.25 0.45 0.75 1"/>
            <geom type="capsule" fromto="-0.05 0 0.138 -0.375 0 0.138" size="0.054" rgba="0.75 0.75 0.78 1"/>

            <body name="forearm_link" pos="-0.425 0 0">
              <joint name="elbow_joint" class="arm_joint" axis="0 0 1" range="-3.141592653589793 3.141592653589793"/>
              <inertial pos="-0.2422 0 0.0265" mass="2.846" diaginertia="0.002277 0.03758 0.03758"/>
              <geom type="cylinder" pos="0 0 0.09" size="0.055 0.065" rgba="0.25 0.45 0.75 1"/>
              <geom type="capsule" fromto="-0.05 0 0.02 -0.35 0 0.02" size="0.04" rgba="0.75 0.75 0.78 1"/>

              <body name="wrist_1_link" pos="-0.3922 0 0">
                <joint name="wrist_1_joint" class="arm_joint" axis="0 0 1" range="-6.283185307179586 6.283185307179586"/>
                <inertial pos="0 -0.01634 0.1315" mass="1.37" diaginertia="0.002338 0.002338 0.001387"/>
                <geom type="cylinder" pos="0 0 0.105" size="0.045 0.06" rgba="0.25 0.45 0.75 1"/>

                <body name="wrist_2_link" pos="0 0 0.1333" quat="0.7071067811865476 0.7071067811865476 0 0">
                  <joint name="wrist_2_joint" class="arm_joint" axis="0 0 1" range="-6.283185307179586 6.283185307179586"/>
                  <inertial pos="0 0.01634 0.0979" mass="1.3" diaginertia="0.002218 0.002218 0.001316"/>
                  <geom type="cylinder" pos="0 0 0.07" size="0.045 0.05" rgba="0.25 0.45 0.75 1"/>

                  <body name="wrist_3_link" pos="0 0 0.0997" quat="0.7071067811865476 -0.7071067811865476 0 0">
                    <joint name="wrist_3_joint" class="arm_joint" axis="0 0 1" range="-6.283185307179586 6.283185307179586"/>
                    <inertial pos="0 0 0.098441" mass="0.365" diaginertia="0.000173 0.000173 0.000292"/>
                    <geom type="cylinder" pos="0 0 0.08" size="0.04 0.02" rgba="0.2 0.2 0.22 1"/>

                    <!-- Everything past the flange: its interaction with wrist_3_link is what the
                         wrist F/T sensor measures. -->
                    <body name="tool" pos="0 0 0.0996">
                      <site name="tool0" pos="0 0 0" size="0.012"/>
                      <inertial pos="0 0 0.06" mass="1.0" diaginertia="0.0024 0.0024 0.0006"/>
                      <geom name="spindle" type="cylinder" pos="0 0 0.055" size="0.035 0.055" rgba="0.95 0.55 0.1 1"/>
                      <site name="contact_point" pos="0 0 0.16" size="0.008"/>
                      <!-- The brush pad rides on a sprung slide: its compliance (8 kN/m, 120 N s/m)
                           is this joint's, so it does not depend on MuJoCo's contact softness.
                           It bottoms out after 15 mm. Kinematics (pinocchio) locks it at 0. -->
                      <body name="pad_body" pos="0 0 0.11">
                        <joint name="pad_compression" type="slide" axis="0 0 1" stiffness="8000"
                               damping="120" springref="0" range="-0.015 0.002" armature="0.01"/>
                        <inertial pos="0 0 0" mass="0.2" diaginertia="0.0002 0.0002 0.0002"/>
                        <geom name="pad" type="sphere" size="0.05" rgba="0.3 0.3 0.3 1"
                              contype="1" conaffinity="1" group="2" condim="3" friction="0.3 0.005 0.0001"
                              solref="0.02 1" solimp="0.9 0.99 0.003"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <sensor>
    <force name="ft_force" site="tool0"/>
    <torque name="ft_torque" site="tool0"/>
  </sensor>
</mujoco>
