<!-- shrinkrl Reacher: a two-link planar arm (hinges about z) whose fingertip
     should reach a target that moves on two slide joints. Matches Gym's
     Reacher-v2 model: RK4, dt 0.01, joint armature 1 and damping 1, motor
     gear 200 with control range +-1. Only the arm links can collide, and
     nothing they could hit has conaffinity, so there are no contacts. -->
<mujoco model="shrinkrl_reacher">
  <compiler angle="radian" inertiafromgeom="true"/>
  <option timestep="0.01" integrator="RK4" gravity="0 0 -9.81"/>

  <default>
    <joint limited="true" armature="1" damping="1"/>
    <geom contype="0" friction="1 0.1 0.1" rgba="0.7 0.7 0 1"/>
  </default>

  <worldbody>
    <!-- Arena: floor and the four walls (visual). -->
    <geom name="ground" type="plane" pos="0 0 0" size="1 1 10"
          contype="0" conaffinity="0" rgba="0.9 0.9 0.9 1"/>
    <geom name="sideS" type="capsule" fromto="-.3 -.3 .01 .3 -.3 .01"
          size=".02" conaffinity="0" rgba="0.9 0.4 0.6 1"/>
    <geom name="sideE" type="capsule" fromto=".3 -.3 .01 .3 .3 .01"
          size=".02" conaffinity="0" rgba="0.9 0.4 0.6 1"/>
    <geom name="sideN" type="capsule" fromto="-.3 .3 .01 .3 .3 .01"
          size=".02" conaffinity="0" rgba="0.9 0.4 0.6 1"/>
    <geom name="sideW" type="capsule" fromto="-.3 -.3 .01 -.3 .3 .01"
          size=".02" conaffinity="0" rgba="0.9 0.4 0.6 1"/>

    <!-- Arm. -->
    <geom name="root" type="cylinder" fromto="0 0 0 0 0 0.02" size=".011"
          contype="0" conaffinity="0" rgba="0.9 0.4 0.6 1"/>
    <body name="body0" pos="0 0 .01">
      <geom name="link0" type="capsule" fromto="0 0 0 0.1 0 0" size=".01"
            rgba="0.0 0.4 0.6 1"/>
      <joint name="joint0" type="hinge" pos="0 0 0" axis="0 0 1"
             limited="false"/>
      <body name="body1" pos="0.1 0 0">
        <joint name="joint1" type="hinge" pos="0 0 0" axis="0 0 1"
               limited="true" range="-3.0 3.0"/>
        <geom name="link1" type="capsule" fromto="0 0 0 0.1 0 0" size=".01"
              rgba="0.0 0.4 0.6 1"/>
        <body name="fingertip" pos="0.11 0 0">
          <geom name="fingertip" type="sphere" pos="0 0 0" size=".01"
                contype="0" rgba="0.0 0.8 0.6 1"/>
        </body>
      </body>
    </body>

    <!-- Target: the slides' ref equals the body offset, so qpos[2:4] is the
         target's world x, y. -->
    <body name="target" pos=".1 -.1 .01">
      <joint name="target_x" type="slide" pos="0 0 0" axis="1 0 0"
             limited="true" range="-.27 .27" ref=".1"
             armature="0" damping="0" stiffness="0"/>
      <joint name="target_y" type="slide" pos="0 0 0" axis="0 1 0"
             limited="true" range="-.27 .27" ref="-.1"
             armature="0" damping="0" stiffness="0"/>
      <geom name="target" type="sphere" pos="0 0 0" size=".009"
            contype="0" conaffinity="0" rgba="0.9 0.2 0.2 1"/>
    </body>
  </worldbody>

  <actuator>
    <motor joint="joint0" gear="200.0" ctrllimited="true" ctrlrange="-1.0 1.0"/>
    <motor joint="joint1" gear="200.0" ctrllimited="true" ctrlrange="-1.0 1.0"/>
  </actuator>
</mujoco>
