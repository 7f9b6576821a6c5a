<!-- shrinkrl Ant: a sphere torso on a free joint with four two-link legs
     (hip about z, ankle about the leg's horizontal normal). Matches Gym's
     Ant-v2/v3/v4 model: RK4, dt 0.01; joint armature 1, damping 1; geoms
     condim 3, density 5, friction 1 .5 .5, margin 0.01, conaffinity 0 (only
     the floor has conaffinity, so legs touch the floor but not each other);
     eight motors, gear 150, control range +-1. -->
<mujoco model="shrinkrl_ant">
  <compiler angle="degree" inertiafromgeom="true"/>
  <option timestep="0.01" integrator="RK4"/>

  <default>
    <joint limited="true" armature="1" damping="1"/>
    <geom conaffinity="0" condim="3" density="5.0" friction="1 0.5 0.5"
          margin="0.01" rgba="0.8 0.6 0.4 1"/>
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
    <geom name="floor" material="grid" type="plane" pos="0 0 0" size="40 40 40"
          conaffinity="1" condim="3"/>

    <body name="torso" pos="0 0 0.75">
      <geom name="torso_geom" type="sphere" pos="0 0 0" size="0.25"/>
      <joint name="root" type="free" pos="0 0 0" limited="false"
             armature="0" damping="0" margin="0.01"/>

      <body name="front_left_leg" pos="0 0 0">
        <geom name="aux_1_geom" type="capsule" fromto="0 0 0 0.2 0.2 0"
              size="0.08"/>
        <body name="aux_1" pos="0.2 0.2 0">
          <joint name="hip_1" type="hinge" pos="0 0 0" axis="0 0 1"
                 range="-30 30"/>
          <geom name="left_leg_geom" type="capsule" fromto="0 0 0 0.2 0.2 0"
                size="0.08"/>
          <body pos="0.2 0.2 0">
            <joint name="ankle_1" type="hinge" pos="0 0 0" axis="-1 1 0"
                   range="30 70"/>
            <geom name="left_ankle_geom" type="capsule"
                  fromto="0 0 0 0.4 0.4 0" size="0.08"/>
          </body>
        </body>
      </body>

      <body name="front_right_leg" pos="0 0 0">
        <geom name="aux_2_geom" type="capsule" fromto="0 0 0 -0.2 0.2 0"
              size="0.08"/>
        <body name="aux_2" pos="-0.2 0.2 0">
          <joint name="hip_2" type="hinge" pos="0 0 0" axis="0 0 1"
                 range="-30 30"/>
          <geom name="right_leg_geom" type="capsule"
                fromto="0 0 0 -0.2 0.2 0" size="0.08"/>
          <body pos="-0.2 0.2 0">
            <joint name="ankle_2" type="hinge" pos="0 0 0" axis="1 1 0"
                   range="-70 -30"/>
            <geom name="right_ankle_geom" type="capsule"
                  fromto="0 0 0 -0.4 0.4 0" size="0.08"/>
          </body>
        </body>
      </body>

      <body name="back_leg" pos="0 0 0">
        <geom name="aux_3_geom" type="capsule" fromto="0 0 0 -0.2 -0.2 0"
              size="0.08"/>
        <body name="aux_3" pos="-0.2 -0.2 0">
          <joint name="hip_3" type="hinge" pos="0 0 0" axis="0 0 1"
                 range="-30 30"/>
          <geom name="back_leg_geom" type="capsule"
                fromto="0 0 0 -0.2 -0.2 0" size="0.08"/>
          <body pos="-0.2 -0.2 0">
            <joint name="ankle_3" type="hinge" pos="0 0 0" axis="-1 1 0"
                   range="-70 -30"/>
            <geom name="third_ankle_geom" type="capsule"
                  fromto="0 0 0 -0.4 -0.4 0" size="0.08"/>
          </body>
        </body>
      </body>

      <body name="right_back_leg" pos="0 0 0">
        <geom name="aux_4_geom" type="capsule" fromto="0 0 0 0.2 -0.2 0"
              size="0.08"/>
        <body name="aux_4" pos="0.2 -0.2 0">
          <joint name="hip_4" type="hinge" pos="0 0 0" axis="0 0 1"
                 range="-30 30"/>
          <geom name="rightback_leg_geom" type="capsule"
                fromto="0 0 0 0.2 -0.2 0" size="0.08"/>
          <body pos="0.2 -0.2 0">
            <joint name="ankle_4" type="hinge" pos="0 0 0" axis="1 1 0"
                   range="30 70"/>
            <geom name="fourth_ankle_geom" type="capsule"
                  fromto="0 0 0 0.4 -0.4 0" size="0.08"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Actuator order is the Gym one (back right leg first). -->
  <actuator>
    <motor joint="hip_4" gear="150" ctrllimited="true" ctrlrange="-1.0 1.0"/>
    <motor joint="ankle_4" gear="150" ctrllimited="true" ctrlrange="-1.0 1.0"/>
    <motor joint="hip_1" gear="150" ctrllimited="true" ctrlrange="-1.0 1.0"/>
    <motor joint="ankle_1" gear="150" ctrllimited="true" ctrlrange="-1.0 1.0"/>
    <motor joint="hip_2" gear="150" ctrllimited="true" ctrlrange="-1.0 1.0"/>
    <motor joint="ankle_2" gear="150" ctrllimited="true" ctrlrange="-1.0 1.0"/>
    <motor joint="hip_3" gear="150" ctrllimited="true" ctrlrange="-1.0 1.0"/>
    <motor joint="ankle_3" gear="150" ctrllimited="true" ctrlrange="-1.0 1.0"/>
  </actuator>
</mujoco>
