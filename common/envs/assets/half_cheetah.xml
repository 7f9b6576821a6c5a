<!-- shrinkrl HalfCheetah: a planar two-legged runner (torso with head, back
     and front legs of thigh, shin, foot) matching the Gym v3 HalfCheetah
     problem (docs/envs.md). Local coordinates, angles in radians;
     the total mass is rescaled to 14. -->
<mujoco model="half_cheetah">
  <compiler angle="radian" coordinate="local" inertiafromgeom="true"
            settotalmass="14"/>
  <option gravity="0 0 -9.81" timestep="0.01"/>
  <default>
    <joint armature=".1" damping=".01" limited="true" stiffness="8"
           solimplimit="0 .8 .03" solreflimit=".02 1"/>
    <geom contype="1" conaffinity="0" condim="3" friction=".4 .1 .1"
          solimp="0.0 0.8 0.01" solref="0.02 1" rgba="0.8 0.6 0.4 1"/>
    <motor ctrllimited="true" ctrlrange="-1 1"/>
  </default>
  <!-- Looks only (shrinkrl render): a sky and a checker floor. -->
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.4 0.6 0.8"
             rgb2="0 0 0" width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.1 0.2 0.3"
             rgb2="0.2 0.3 0.4" width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true"
              reflectance="0.2"/>
  </asset>
  <worldbody>
    <light directional="true" pos="0 0 4" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="floor" material="grid" type="plane" pos="0 0 0" size="40 40 40" condim="3"
          conaffinity="1"/>
    <body name="torso" pos="0 0 .7">
      <joint name="rootx" type="slide" pos="0 0 0" axis="1 0 0" limited="false"
             armature="0" damping="0" stiffness="0"/>
      <joint name="rootz" type="slide" pos="0 0 0" axis="0 0 1" limited="false"
             armature="0" damping="0" stiffness="0"/>
      <joint name="rooty" type="hinge" pos="0 0 0" axis="0 1 0" limited="false"
             armature="0" damping="0" stiffness="0"/>
      <geom name="torso" type="capsule" fromto="-.5 0 0 .5 0 0" size="0.046"/>
      <geom name="head" type="capsule" pos=".6 0 .1" axisangle="0 1 0 .87"
            size="0.046 .15"/>
      <body name="bthigh" pos="-.5 0 0">
        <joint name="bthigh" type="hinge" pos="0 0 0" axis="0 1 0" damping="6"
               stiffness="240" range="-.52 1.05"/>
        <geom name="bthigh" type="capsule" pos=".1 0 -.13"
              axisangle="0 1 0 -3.8" size="0.046 .145"/>
        <body name="bshin" pos=".16 0 -.25">
          <joint name="bshin" type="hinge" pos="0 0 0" axis="0 1 0"
                 damping="4.5" stiffness="180" range="-.785 .785"/>
          <geom name="bshin" type="capsule" pos="-.14 0 -.07"
                axisangle="0 1 0 -2.03" size="0.046 .15"/>
          <body name="bfoot" pos="-.28 0 -.14">
            <joint name="bfoot" type="hinge" pos="0 0 0" axis="0 1 0"
                   damping="3" stiffness="120" range="-.4 .785"/>
            <geom name="bfoot" type="capsule" pos=".03 0 -.097"
                  axisangle="0 1 0 -.27" size="0.046 .094"/>
          </body>
        </body>
      </body>
      <body name="fthigh" pos=".5 0 0">
        <joint name="fthigh" type="hinge" pos="0 0 0" axis="0 1 0"
               damping="4.5" stiffness="180" range="-1 .7"/>
        <geom name="fthigh" type="capsule" pos="-.07 0 -.12"
              axisangle="0 1 0 .52" size="0.046 .133"/>
        <body name="fshin" pos="-.14 0 -.24">
          <joint name="fshin" type="hinge" pos="0 0 0" axis="0 1 0" damping="3"
                 stiffness="120" range="-1.2 .87"/>
          <geom name="fshin" type="capsule" pos=".065 0 -.09"
                axisangle="0 1 0 -.6" size="0.046 .106"/>
          <body name="ffoot" pos=".13 0 -.18">
            <joint name="ffoot" type="hinge" pos="0 0 0" axis="0 1 0"
                   damping="1.5" stiffness="60" range="-.5 .5"/>
            <geom name="ffoot" type="capsule" pos=".045 0 -.07"
                  axisangle="0 1 0 -.6" size="0.046 .07"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="bthigh" joint="bthigh" gear="120"/>
    <motor name="bshin" joint="bshin" gear="90"/>
    <motor name="bfoot" joint="bfoot" gear="60"/>
    <motor name="fthigh" joint="fthigh" gear="120"/>
    <motor name="fshin" joint="fshin" gear="60"/>
    <motor name="ffoot" joint="ffoot" gear="30"/>
  </actuator>
</mujoco>
