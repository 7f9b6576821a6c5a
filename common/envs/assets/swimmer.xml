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
  <worldbody>
    <light directional="true" pos="0 0 4" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="floor" type="plane" pos="0 0 -0.1" size="40 40 0.1" condim="3"
          conaffinity="1" rgba="0.8 0.9 0.8 1"/>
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
