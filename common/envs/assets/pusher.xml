<!-- shrinkrl Pusher: a 7-joint arm (PR2-like right arm) that pushes a light
     cylinder ("object") onto a goal marker on a table. Matches Gym's
     Pusher-v2 model: Euler, dt 0.01, no gravity, 20 solver iterations; joint
     armature 0.04 and damping 1 by default; geoms condim 1, margin 0.002,
     density 300, friction .8 .1 .1, no collisions unless enabled per geom
     (table, the gripper capsules, the object's cylinder). Motors: gear 1,
     control range +-2. -->
<mujoco model="shrinkrl_pusher">
  <compiler angle="radian" inertiafromgeom="true"/>
  <option timestep="0.01" integrator="Euler" gravity="0 0 0" iterations="20"/>

  <default>
    <joint limited="true" armature="0.04" damping="1"/>
    <geom contype="0" conaffinity="0" condim="1" margin="0.002" density="300"
          friction=".8 .1 .1"/>
  </default>

  <worldbody>
    <geom name="table" type="plane" pos="0 0.5 -0.325" size="1 1 0.1"
          contype="1" conaffinity="1"/>

    <body name="r_shoulder_pan_link" pos="0 -0.6 0">
      <!-- e1/e2 and their pupils are the "eyes" of the robot's head. -->
      <geom name="e1" type="sphere" pos="-0.06 0.05 0.2" size="0.05"
            rgba="0.6 0.6 0.6 1"/>
      <geom name="e2" type="sphere" pos="0.06 0.05 0.2" size="0.05"
            rgba="0.6 0.6 0.6 1"/>
      <geom name="e1p" type="sphere" pos="-0.06 0.09 0.2" size="0.03"
            rgba="0.1 0.1 0.1 1"/>
      <geom name="e2p" type="sphere" pos="0.06 0.09 0.2" size="0.03"
            rgba="0.1 0.1 0.1 1"/>
      <geom name="sp" type="capsule" fromto="0 0 -0.4 0 0 0.2" size="0.1"/>
      <joint name="r_shoulder_pan_joint" type="hinge" pos="0 0 0"
             axis="0 0 1" range="-2.2854 1.714602" damping="1.0"/>

      <body name="r_shoulder_lift_link" pos="0.1 0 0">
        <geom name="sl" type="capsule" fromto="0 -0.1 0 0 0.1 0" size="0.1"/>
        <joint name="r_shoulder_lift_joint" type="hinge" pos="0 0 0"
               axis="0 1 0" range="-0.5236 1.3963" damping="1.0"/>

        <body name="r_upper_arm_roll_link" pos="0 0 0">
          <geom name="uar" type="capsule" fromto="-0.1 0 0 0.1 0 0"
                size="0.02"/>
          <joint name="r_upper_arm_roll_joint" type="hinge" pos="0 0 0"
                 axis="1 0 0" range="-1.5 1.7" damping="0.1"/>

          <body name="r_upper_arm_link" pos="0 0 0">
            <geom name="ua" type="capsule" fromto="0 0 0 0.4 0 0"
                  size="0.06"/>

            <body name="r_elbow_flex_link" pos="0.4 0 0">
              <geom name="ef" type="capsule" fromto="0 -0.02 0 0.0 0.02 0"
                    size="0.06"/>
              <joint name="r_elbow_flex_joint" type="hinge" pos="0 0 0"
                     axis="0 1 0" range="-2.3213 0" damping="0.1"/>

              <body name="r_forearm_roll_link" pos="0 0 0">
                <geom name="fr" type="capsule" fromto="-0.1 0 0 0.1 0 0"
                      size="0.02"/>
                <joint name="r_forearm_roll_joint" type="hinge" pos="0 0 0"
                       axis="1 0 0" limited="true" range="-1.5 1.5"
                       damping=".1"/>

                <body name="r_forearm_link" pos="0 0 0">
                  <geom name="fa" type="capsule" fromto="0 0 0 0.291 0 0"
                        size="0.05"/>

                  <body name="r_wrist_flex_link" pos="0.321 0 0">
                    <geom name="wf" type="capsule" fromto="0 -0.02 0 0 0.02 0"
                          size="0.01"/>
                    <joint name="r_wrist_flex_joint" type="hinge"
                           pos="0 0 0" axis="0 1 0" range="-1.094 0"
                           damping=".1"/>

                    <body name="r_wrist_roll_link" pos="0 0 0">
                      <joint name="r_wrist_roll_joint" type="hinge"
                             pos="0 0 0" axis="1 0 0" limited="true"
                             range="-1.5 1.5" damping="0.1"/>
                      <!-- The observed "fingertip" is this body's origin. -->
                      <body name="tips_arm" pos="0 0 0">
                        <geom name="tip_arml" type="sphere"
                              pos="0.1 -0.1 0." size="0.01"/>
                        <geom name="tip_armr" type="sphere"
                              pos="0.1 0.1 0." size="0.01"/>
                      </body>
                      <!-- The gripper: the only arm geoms that collide. -->
                      <geom type="capsule" fromto="0 -0.1 0. 0.0 +0.1 0"
                            size="0.02" contype="1" conaffinity="1"/>
                      <geom type="capsule" fromto="0 -0.1 0. 0.1 -0.1 0"
                            size="0.02" contype="1" conaffinity="1"/>
                      <geom type="capsule" fromto="0 +0.1 0. 0.1 +0.1 0."
                            size="0.02" contype="1" conaffinity="1"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>

    <!-- Object: note the joint order (y slide first, then x), which fixes
         the meaning of qpos[7:9]. -->
    <body name="object" pos="0.45 -0.05 -0.275">
      <geom type="sphere" size="0.05 0.05 0.05" density="0.00001"
            conaffinity="0" rgba="1 1 1 0"/>
      <geom type="cylinder" size="0.05 0.05 0.05" density="0.00001"
            contype="1" conaffinity="0" rgba="1 1 1 1"/>
      <joint name="obj_slidey" type="slide" pos="0 0 0" axis="0 1 0"
             range="-10.3213 10.3" damping="0.5"/>
      <joint name="obj_slidex" type="slide" pos="0 0 0" axis="1 0 0"
             range="-10.3213 10.3" damping="0.5"/>
    </body>

    <body name="goal" pos="0.45 -0.05 -0.3230">
      <geom type="cylinder" size="0.08 0.001 0.1" density="0.00001"
            contype="0" conaffinity="0" rgba="1 0 0 1"/>
      <joint name="goal_slidey" type="slide" pos="0 0 0" axis="0 1 0"
             range="-10.3213 10.3" damping="0.5"/>
      <joint name="goal_slidex" type="slide" pos="0 0 0" axis="1 0 0"
             range="-10.3213 10.3" damping="0.5"/>
    </body>
  </worldbody>

  <actuator>
    <motor joint="r_shoulder_pan_joint" ctrllimited="true" ctrlrange="-2.0 2.0"/>
    <motor joint="r_shoulder_lift_joint" ctrllimited="true" ctrlrange="-2.0 2.0"/>
    <motor joint="r_upper_arm_roll_joint" ctrllimited="true" ctrlrange="-2.0 2.0"/>
    <motor joint="r_elbow_flex_joint" ctrllimited="true" ctrlrange="-2.0 2.0"/>
    <motor joint="r_forearm_roll_joint" ctrllimited="true" ctrlrange="-2.0 2.0"/>
    <motor joint="r_wrist_flex_joint" ctrllimited="true" ctrlrange="-2.0 2.0"/>
    <motor joint="r_wrist_roll_joint" ctrllimited="true" ctrlrange="-2.0 2.0"/>
  </actuator>
</mujoco>
