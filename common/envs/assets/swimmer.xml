<!-- shrinkrl Swimmer: a three-link planar swimmer in a viscous fluid
     matching the Gym v3 Swimmer problem (docs/envs.md). Local
     coordinates, angles in degrees; no contacts (collision="predefined"
     without pairs). -->
<mujoco model="swimmer">
  <compiler angle="degree" coordinate="local" inertiafromgeom="true"/>
  <option collision="predefined" density="4000" integrator="RK4"
          timestep="0.01" viscosity="0.1"/>
  <default>
    <geom contype="1" conaffinity="1" condim="1" rgba="0.8 0.6 0.4 1"/>
    <joint armature="0.1"/>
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
    <geom name="floor" material="grid" type="plane" pos="0 0 -0.1" size="40 40 0.1" condim="3"
          conaffinity="1"/>
    <body name="torso" pos="0 0 0">
      <geom name="torso" type="capsule" fromto="1.5 0 0 0.5 0 0" size="0.1"
            density="1000"/>
      <joint name="slider1" type="slide" pos="0 0 0" axis="1 0 0"/>
      <joint name="slider2" type="slide" pos="0 0 0" axis="0 1 0"/>
      <joint name="free_body_rot" type="hinge" pos="0 0 0" axis="0 0 1"/>
      <body name="mid" pos="0.5 0 0">
        <geom name="mid" type="capsule" fromto="0 0 0 -1 0 0" size="0.1"
              density="1000"/>
        <joint name="motor1_rot" type="hinge" pos="0 0 0" axis="0 0 1"
               limited="true" range="-100 100"/>
        <body name="back" pos="-1 0 0">
          <geom name="back" type="capsule" fromto="0 0 0 -1 0 0" size="0.1"
                density="1000"/>
          <joint name="motor2_rot" type="hinge" pos="0 0 0" axis="0 0 1"
                 limited="true" range="-100 100"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor1" joint="motor1_rot" gear="150" ctrllimited="true"
           ctrlrange="-1 1"/>
    <motor name="motor2" joint="motor2_rot" gear="150" ctrllimited="true"
           ctrlrange="-1 1"/>
  </actuator>
</mujoco>
