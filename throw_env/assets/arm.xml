<!--
  7-DoF anthropomorphic throwing arm on a fixed torso (basket-throw project).

  Frames: world z up, the arm throws towards +x in the plane y = 0.
  The torso frame sits at world (-0.5, 0, 0.1) (top of the base plate); the
  shoulder joint centre is 1.5 m above it, at world (-0.5, 0, 1.6). The
  torso geometry is offset towards +y so that the right arm swings freely in
  the plane y = 0.

  Kinematic chain (all joints hinges, angles in rad, zero = arm hanging
  straight down with the palm facing +x):
    shoulder_flex  about -y  (+ swings the arm forward/up towards +x)
    shoulder_abd   about -x  (+ lifts the arm sideways, away from the torso)
    shoulder_rot   about the upper-arm axis
    elbow          about -y  (+ flexes the forearm forward), 0.30 m below the shoulder
    wrist_pron     about the forearm axis (pronation/supination)
    wrist_flex     about -y  (+ flexes the hand towards the palm), 0.28 m below the elbow
    wrist_dev      about -x  (radial/ulnar deviation)
  ball_site (centre of the held ball) is 0.10 m beyond the wrist centre along
  the hand axis: maximum reach 0.68 m.

  Masses: upper arm 2.5 kg, forearm 1.5 kg, hand 0.5 kg (uniform-cylinder /
  box inertias). Motors act directly on the joints (gear 1), ctrlrange =
  forcerange = torque limits in N m.

  Collision bits: floor/basket 1, arm 2, ball 4. Arm geoms have
  conaffinity 0, so the arm collides with nothing but the floor; the torso
  is visual only.
-->
<mujoco model="throwing_arm">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.002" integrator="RK4"/>

  <default>
    <default class="arm">
      <joint type="hinge" limited="true"/>
      <motor gear="1"/>
      <default class="visual">
        <geom type="capsule" contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <geom type="capsule" contype="2" conaffinity="0" group="3" density="0"/>
      </default>
      <default class="shoulder">
        <joint armature="0.1" damping="0.5"/>
        <motor ctrlrange="-150 150" forcerange="-150 150"/>
      </default>
      <default class="elbow">
        <joint armature="0.05" damping="0.3"/>
        <motor ctrlrange="-100 100" forcerange="-100 100"/>
      </default>
      <default class="wrist">
        <joint armature="0.02" damping="0.1"/>
        <motor ctrlrange="-40 40" forcerange="-40 40"/>
        <default class="wrist_dev">
          <motor ctrlrange="-30 30" forcerange="-30 30"/>
        </default>
      </default>
    </default>
  </default>

  <asset>
    <material name="shell" rgba="0.85 0.85 0.88 1"/>
    <material name="joint_dark" rgba="0.18 0.18 0.2 1"/>
    <material name="accent" rgba="0.95 0.45 0.1 1"/>
    <material name="hand" rgba="0.3 0.3 0.35 1"/>
  </asset>

  <worldbody>
    <body name="torso" pos="-0.5 0 0.1" childclass="arm">
      <inertial pos="0 0.22 0.9" mass="30" diaginertia="3 3 0.5"/>
      <!-- base plate on the floor, pedestal, torso, shoulder bracket -->
      <geom name="base_plate" class="visual" type="cylinder" pos="0 0.22 -0.05" size="0.25 0.05"
        material="joint_dark"/>
      <geom name="pedestal" class="visual" type="cylinder" fromto="0 0.22 0 0 0.22 1.0" size="0.07"
        material="shell"/>
      <geom name="torso_shell" class="visual" type="box" pos="0 0.24 1.3" size="0.09 0.1 0.3"
        material="shell"/>
      <geom name="neck" class="visual" type="cylinder" fromto="0 0.24 1.6 0 0.24 1.7" size="0.04"
        material="joint_dark"/>
      <geom name="head" class="visual" type="sphere" pos="0 0.24 1.8" size="0.1" material="shell"/>
      <geom name="shoulder_bracket" class="visual" type="cylinder" fromto="0 0.14 1.5 0 0.07 1.5"
        size="0.06" material="joint_dark"/>
      <site name="shoulder_site" pos="0 0 1.5" size="0.01" rgba="1 0 0 0" group="4"/>

      <body name="upper_arm" pos="0 0 1.5">
        <inertial pos="0 0 -0.14" mass="2.5" diaginertia="0.0200 0.0200 0.0025"/>
        <joint name="shoulder_flex" class="shoulder" axis="0 -1 0" range="-2.09 3.14"/>
        <joint name="shoulder_abd" class="shoulder" axis="-1 0 0" range="-0.5 2.6"/>
        <joint name="shoulder_rot" class="shoulder" axis="0 0 1" range="-1.57 1.57"/>
        <geom name="shoulder_ball" class="visual" type="sphere" size="0.06" material="joint_dark"/>
        <geom name="upper_arm_shell" class="visual" fromto="0 0 -0.05 0 0 -0.25" size="0.045"
          material="shell"/>
        <geom name="upper_arm_collision" class="collision" fromto="0 0 0 0 0 -0.3" size="0.05"/>

        <body name="forearm" pos="0 0 -0.3">
          <inertial pos="0 0 -0.12" mass="1.5" diaginertia="0.0103 0.0103 0.0009"/>
          <joint name="elbow" class="elbow" axis="0 -1 0" range="0 2.6"/>
          <site name="elbow_site" size="0.01" rgba="1 0 0 0" group="4"/>
          <geom name="elbow_cap" class="visual" type="cylinder" fromto="0 -0.05 0 0 0.05 0"
            size="0.045" material="joint_dark"/>
          <geom name="forearm_shell" class="visual" fromto="0 0 -0.04 0 0 -0.24" size="0.035"
            material="shell"/>
          <geom name="forearm_collision" class="collision" fromto="0 0 0 0 0 -0.28" size="0.04"/>

          <body name="hand" pos="0 0 -0.28">
            <inertial pos="-0.03 0 -0.07" mass="0.5" diaginertia="0.00102 0.00075 0.00049"/>
            <joint name="wrist_pron" class="wrist" axis="0 0 1" range="-1.57 1.57"/>
            <joint name="wrist_flex" class="wrist" axis="0 -1 0" range="-1.22 1.22"/>
            <joint name="wrist_dev" class="wrist_dev" axis="-1 0 0" range="-0.4 0.5"/>
            <site name="wrist_site" size="0.01" rgba="1 0 0 0" group="4"/>
            <geom name="wrist_ball" class="visual" type="sphere" size="0.035" material="joint_dark"/>
            <geom name="palm" class="visual" type="box" pos="-0.05 0 -0.085" size="0.015 0.04 0.055"
              material="hand"/>
            <geom name="finger_index" class="visual" fromto="-0.04 0.025 -0.14 0.0 0.025 -0.16"
              size="0.009" material="hand"/>
            <geom name="finger_middle" class="visual" fromto="-0.04 0.0 -0.14 0.0 0.0 -0.165"
              size="0.009" material="hand"/>
            <geom name="finger_ring" class="visual" fromto="-0.04 -0.025 -0.14 0.0 -0.025 -0.16"
              size="0.009" material="hand"/>
            <geom name="thumb" class="visual" fromto="-0.04 0.045 -0.06 -0.005 0.05 -0.08"
              size="0.009" material="hand"/>
            <geom name="hand_collision" class="collision" type="box" pos="-0.05 0 -0.085"
              size="0.015 0.04 0.055"/>
            <site name="ball_site" pos="0 0 -0.1" size="0.01" rgba="0.95 0.45 0.1 1" group="4"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor class="shoulder" name="shoulder_flex" joint="shoulder_flex"/>
    <motor class="shoulder" name="shoulder_abd" joint="shoulder_abd"/>
    <motor class="shoulder" name="shoulder_rot" joint="shoulder_rot"/>
    <motor class="elbow" name="elbow" joint="elbow"/>
    <motor class="wrist" name="wrist_pron" joint="wrist_pron"/>
    <motor class="wrist" name="wrist_flex" joint="wrist_flex"/>
    <motor class="wrist_dev" name="wrist_dev" joint="wrist_dev"/>
  </actuator>

  <keyframe>
    <!-- arm hanging down slightly forward, elbow a little bent; in scene.xml the
         remaining qpos entries (the ball's free joint) take their qpos0 values -->
    <key name="home" qpos="0.15 0 0 0.45 0 0.15 0"/>
  </keyframe>
</mujoco>
