<!-- shrinkrl InvertedPendulum: a cart on a rail (slide x) carrying one pole
     (hinge y). Matches Gym's InvertedPendulum-v2 model: RK4, dt 0.02, joint
     damping 1, no contacts (every geom has contype 0), motor gear 100 with
     control range +-3. MuJoCo 2.2 needs ctrllimited/limited written out. -->
<mujoco model="shrinkrl_inverted_pendulum">
  <compiler angle="degree" inertiafromgeom="true"/>
  <option timestep="0.02" integrator="RK4" gravity="0 0 -9.81"/>

  <default>
    <joint limited="true" damping="1" armature="0"/>
    <geom contype="0" friction="1 0.1 0.1" rgba="0.7 0.7 0 1"/>
    <motor ctrllimited="true" ctrlrange="-3 3"/>
  </default>

  <worldbody>
    <!-- The rail is visual only: it cannot collide (contype 0). -->
    <geom name="rail" type="capsule" pos="0 0 0" quat="0.707 0 0.707 0"
          size="0.02 1" rgba="0.3 0.3 0.7 1"/>
    <body name="cart" pos="0 0 0">
      <joint name="slider" type="slide" pos="0 0 0" axis="1 0 0"
             limited="true" range="-1 1"/>
      <geom name="cart" type="capsule" pos="0 0 0" quat="0.707 0 0.707 0"
            size="0.1 0.1"/>
      <body name="pole" pos="0 0 0">
        <joint name="hinge" type="hinge" pos="0 0 0" axis="0 1 0"
               range="-90 90"/>
        <!-- The 1 mm x offset of the top end is in the Gym model too. -->
        <geom name="cpole" type="capsule" fromto="0 0 0 0.001 0 0.6"
              size="0.049 0.3" rgba="0 0.7 0.7 1"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="slide" joint="slider" gear="100"/>
  </actuator>
</mujoco>
