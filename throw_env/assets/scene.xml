<!--
  Basket-throw scene: the throwing arm (arm.xml), floor, lights, the ball and
  the basket.

  ball   : free body, radius 0.035 m, mass 0.06 kg. The environment places it
           kinematically at the hand's "ball_site" until release. Collision
           bits: contype 4, conaffinity 1, so it collides with the floor and
           the basket but never with the arm (arm geoms: contype 2,
           conaffinity 0).
  basket : mocap body whose origin is the centre of the rim (inner radius
           0.12 m). The cup (16 wall segments 0.14 m deep and a bottom) hangs
           below the origin; a thin visual stand 2.2 m long reaches through
           the floor for any rim height in 0.1-2.1 m.
  side   : fixed camera at y = -7.5 looking towards +y at the throwing plane
           y = 0; it frames the arm (x = -0.5) and baskets up to x = 5.2,
           z = 2.1.
-->
<mujoco model="basket_throw_scene">
  <include file="arm.xml"/>

  <statistic center="2.0 0 1.0" extent="4.0"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="90" elevation="-10" offwidth="1280" offheight="960"/>
    <quality shadowsize="4096"/>
  </visual>

  <default>
    <default class="basket">
      <geom contype="1" conaffinity="4" group="1" material="basket" density="0"/>
      <default class="basket_wall">
        <geom type="box" size="0.004 0.0275 0.07"/>
      </default>
    </default>
  </default>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512"
      height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
      rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="2 2"
      reflectance="0.2"/>
    <material name="ball" rgba="0.95 0.45 0.1 1"/>
    <material name="basket" rgba="0.85 0.1 0.1 1"/>
    <material name="stand" rgba="0.5 0.5 0.5 1"/>
  </asset>

  <worldbody>
    <light pos="1.5 -1 5" dir="0 0.2 -1" directional="true"/>
    <light pos="2 -4 4" dir="0 1 -1" diffuse="0.3 0.3 0.3" castshadow="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="groundplane" contype="1"
      conaffinity="6"/>

    <camera name="side" pos="2.2 -7.5 1.2" xyaxes="1 0 0 0 0.04 1" fovy="40"/>

    <body name="ball" pos="-0.229 0 0.999">
      <freejoint name="ball"/>
      <inertial pos="0 0 0" mass="0.06" diaginertia="2.94e-5 2.94e-5 2.94e-5"/>
      <geom name="ball" type="sphere" size="0.035" material="ball" contype="4" conaffinity="1"
        density="0"/>
    </body>

    <body name="basket" mocap="true" pos="3.0 0 1.0" childclass="basket">
      <site name="basket_rim" size="0.01" rgba="1 1 1 0" group="4"/>
      <geom class="basket_wall" pos="0.1240 0.0000 -0.07" euler="0 0 0.0000"/>
      <geom class="basket_wall" pos="0.1146 0.0475 -0.07" euler="0 0 0.3927"/>
      <geom class="basket_wall" pos="0.0877 0.0877 -0.07" euler="0 0 0.7854"/>
      <geom class="basket_wall" pos="0.0475 0.1146 -0.07" euler="0 0 1.1781"/>
      <geom class="basket_wall" pos="0.0000 0.1240 -0.07" euler="0 0 1.5708"/>
      <geom class="basket_wall" pos="-0.0475 0.1146 -0.07" euler="0 0 1.9635"/>
      <geom class="basket_wall" pos="-0.0877 0.0877 -0.07" euler="0 0 2.3562"/>
      <geom class="basket_wall" pos="-0.1146 0.0475 -0.07" euler="0 0 2.7489"/>
      <geom class="basket_wall" pos="-0.1240 0.0000 -0.07" euler="0 0 3.1416"/>
      <geom class="basket_wall" pos="-0.1146 -0.0475 -0.07" euler="0 0 3.5343"/>
      <geom class="basket_wall" pos="-0.0877 -0.0877 -0.07" euler="0 0 3.9270"/>
      <geom class="basket_wall" pos="-0.0475 -0.1146 -0.07" euler="0 0 4.3197"/>
      <geom class="basket_wall" pos="-0.0000 -0.1240 -0.07" euler="0 0 4.7124"/>
      <geom class="basket_wall" pos="0.0475 -0.1146 -0.07" euler="0 0 5.1051"/>
      <geom class="basket_wall" pos="0.0877 -0.0877 -0.07" euler="0 0 5.4978"/>
      <geom class="basket_wall" pos="0.1146 -0.0475 -0.07" euler="0 0 5.8905"/>
      <geom name="basket_bottom" type="cylinder" pos="0 0 -0.145" size="0.132 0.005"/>
      <geom name="basket_stand" type="cylinder" fromto="0 0 -0.15 0 0 -2.35" size="0.015"
        material="stand" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
