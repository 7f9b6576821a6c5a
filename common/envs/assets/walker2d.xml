<!-- shrinkrl Walker2d: a planar biped (torso, two legs of thigh, leg, foot)
     matching the Gym v3 Walker2d problem (docs/envs.md). Positions
     are global coordinates, angles in degrees. -->
<mujoco model="walker2d">
  <compiler angle="degree" coordinate="global" inertiafromgeom="true"/>
  <option integrator="RK4" timestep="0.002"/>
  <default>
    <joint armature="0.01" damping="0.1" limited="true"/>
    <geom contype="1" conaffinity="0" condim="3" density="1000"
          friction="0.7 0.1 0.1" rgba="0.8 0.6 0.4 1"/>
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
    <body name="torso" pos="0 0 1.25">
      <joint name="rootx" type="slide" pos="0 0 0" axis="1 0 0" limited="false"
             armature="0" damping="0" stiffness="0"/>
      <joint name="rootz" type="slide" pos="0 0 0" axis="0 0 1" ref="1.25"
             limited="false" armature="0" damping="0" stiffness="0"/>
      <joint name="rooty" type="hinge" pos="0 0 1.25" axis="0 1 0"
             limited="false" armature="0" damping="0" stiffness="0"/>
      <geom name="torso_geom" type="capsule" fromto="0 0 1.45 0 0 1.05"
            size="0.05" friction="0.9"/>
      <body name="thigh" pos="0 0 1.05">
        <joint name="thigh_joint" type="hinge" pos="0 0 1.05" axis="0 -1 0"
               range="-150 0"/>
        <geom name="thigh_geom" type="capsule" fromto="0 0 1.05 0 0 0.6"
              size="0.05" friction="0.9"/>
        <body name="leg" pos="0 0 0.35">
          <joint name="leg_joint" type="hinge" pos="0 0 0.6" axis="0 -1 0"
                 range="-150 0"/>
          <geom name="leg_geom" type="capsule" fromto="0 0 0.6 0 0 0.1"
                size="0.04" friction="0.9"/>
          <body name="foot" pos="0.2 0 0">
            <joint name="foot_joint" type="hinge" pos="0 0 0.1" axis="0 -1 0"
                   range="-45 45"/>
            <geom name="foot_geom" type="capsule" fromto="0 0 0.1 0.2 0 0.1"
                  size="0.06" friction="0.9"/>
          </body>
        </body>
      </body>
      <body name="thigh_left" pos="0 0 1.05">
        <joint name="thigh_left_joint" type="hinge" pos="0 0 1.05"
               axis="0 -1 0" range="-150 0"/>
        <geom name="thigh_left_geom" type="capsule" fromto="0 0 1.05 0 0 0.6"
              size="0.05" friction="0.9"/>
        <body name="leg_left" pos="0 0 0.35">
          <joint name="leg_left_joint" type="hinge" pos="0 0 0.6" axis="0 -1 0"
                 range="-150 0"/>
          <geom name="leg_left_geom" type="capsule" fromto="0 0 0.6 0 0 0.1"
                size="0.04" friction="0.9"/>
          <body name="foot_left" pos="0.2 0 0">
            <joint name="foot_left_joint" type="hinge" pos="0 0 0.1"
                   axis="0 -1 0" range="-45 45"/>
            <geom name="foot_left_geom" type="capsule"
                  fromto="0 0 0.1 0.2 0 0.1" size="0.06" friction="1.9"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="thigh" joint="thigh_joint" gear="100" ctrlrange="-1 1"/>
    <motor name="leg" joint="leg_joint" gear="100" ctrlrange="-1 1"/>
    <motor name="foot" joint="foot_joint" gear="100" ctrlrange="-1 1"/>
    <motor name="thigh_left" joint="thigh_left_joint" gear="100" ctrlrange="-1 1"/>
    <motor name="leg_left" joint="leg_left_joint" gear="100" ctrlrange="-1 1"/>
    <motor name="foot_left" joint="foot_left_joint" gear="100" ctrlrange="-1 1"/>
  </actuator>
</mujoco>
