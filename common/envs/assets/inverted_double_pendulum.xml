<!-- shrinkrl InvertedDoublePendulum: a cart on a rail with two poles in a
     chain. Matches Gym's InvertedDoublePendulum-v2 model: RK4, dt 0.01, joint
     damping 0.05 (hinges unlimited), a tiny x gravity component (1e-5) that
     breaks the symmetry of the upright state, motor gear 500 with control
     range +-1. The reward and termination read the site "tip". -->
<mujoco model="shrinkrl_inverted_double_pendulum">
  <compiler inertiafromgeom="true"/>
  <option timestep="0.01" integrator="RK4" gravity="1e-5 0 -9.81"/>

  <default>
    <joint damping="0.05"/>
    <geom contype="0" friction="1 0.1 0.1" rgba="0.7 0.7 0 1"/>
  </default>

  <worldbody>
    <!-- Floor and rail are visual only (no geom has contype set). -->
    <geom name="floor" type="plane" pos="0 0 -3.0" size="40 40 40"
          rgba="0.8 0.9 0.8 1"/>
    <geom name="rail" type="capsule" pos="0 0 0" quat="0.707 0 0.707 0"
          size="0.02 1" rgba="0.3 0.3 0.7 1"/>
    <body name="cart" pos="0 0 0">
      <joint name="slider" type="slide" pos="0 0 0" axis="1 0 0"
             limited="true" range="-1 1" margin="0.01"/>
      <geom name="cart" type="capsule" pos="0 0 0" quat="0.707 0 0.707 0"
            size="0.1 0.1"/>
      <body name="pole" pos="0 0 0">
        <joint name="hinge" type="hinge" pos="0 0 0" axis="0 1 0"/>
        <geom name="cpole" type="capsule" fromto="0 0 0 0 0 0.6"
              size="0.045 0.3" rgba="0 0.7 0.7 1"/>
        <body name="pole2" pos="0 0 0.6">
          <joint name="hinge2" type="hinge" pos="0 0 0" axis="0 1 0"/>
          <geom name="cpole2" type="capsule" fromto="0 0 0 0 0 0.6"
                size="0.045 0.3" rgba="0 0.7 0.7 1"/>
          <site name="tip" pos="0 0 0.6" size="0.01 0.01"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="slide" joint="slider" gear="500" ctrllimited="true"
           ctrlrange="-1 1"/>
  </actuator>
</mujoco>
