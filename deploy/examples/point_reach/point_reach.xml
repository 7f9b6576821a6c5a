<!-- A point mass in a walled arena, pushed by two motors in x and y, and a
     target (a marker on two unactuated slides that the task file places at
     each reset). The task: deploy/examples/point_reach/point_reach.textproto. -->
<mujoco model="point_reach">
  <compiler angle="radian"/>
  <option timestep="0.01"/>
  <default>
    <joint type="slide" damping="2" limited="false"/>
    <geom contype="1" conaffinity="1" friction="0.5 0.005 0.0001"
          rgba="0.8 0.6 0.4 1"/>
  </default>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.4 0.6 0.8"
             rgb2="0 0 0" width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.1 0.2 0.3"
             rgb2="0.2 0.3 0.4" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="4 4" reflectance="0.2"/>
  </asset>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>
    <!-- shrinkrl render --camera track (the default) uses this view. -->
    <camera name="track" pos="0 -1.8 2.2" xyaxes="1 0 0 0 0.77 0.64"/>
    <geom name="floor" type="plane" size="1.2 1.2 0.1" material="grid"
          contype="0" conaffinity="0"/>
    <geom name="wall_east" type="box" pos="1.05 0 0.05" size="0.05 1.1 0.05"/>
    <geom name="wall_west" type="box" pos="-1.05 0 0.05" size="0.05 1.1 0.05"/>
    <geom name="wall_north" type="box" pos="0 1.05 0.05" size="1.1 0.05 0.05"/>
    <geom name="wall_south" type="box" pos="0 -1.05 0.05" size="1.1 0.05 0.05"/>
    <body name="mass" pos="0 0 0.05">
      <joint name="x" axis="1 0 0"/>
      <joint name="y" axis="0 1 0"/>
      <geom name="mass" type="sphere" size="0.05" mass="1"
            rgba="0.9 0.4 0.1 1"/>
    </body>
    <body name="target" pos="0 0 0.05">
      <joint name="target_x" axis="1 0 0"/>
      <joint name="target_y" axis="0 1 0"/>
      <geom name="target" type="sphere" size="0.04" contype="0"
            conaffinity="0" rgba="0.2 0.8 0.2 0.6"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="push_x" joint="x" gear="1" ctrllimited="true"
           ctrlrange="-1 1"/>
    <motor name="push_y" joint="y" gear="1" ctrllimited="true"
           ctrlrange="-1 1"/>
  </actuator>
</mujoco>
