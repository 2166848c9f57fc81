<!--
  Koch v1.1 follower arm, written by fiveaxis-planner from the kinematic figures of
  haosulab/ManiSkill mani_skill/assets/robots/koch/follower_arm_v1.1_simplified.urdf
  (Apache-2.0; derived from jess-moss/koch-v1-1).

  Each <frame> is the URDF joint origin (xyz, rpy; euler in the URDF's fixed-axis X, Y, Z
  convention) and the body inside it is turned about the joint axis by the middle of the
  URDF's joint range, so a joint angle of zero here is LeRobot's degree-mode zero (the
  middle of the range). Names and zeros map to the reference file as
      joint_1 = shoulder_pan,  q_urdf = q_planner + 0
      joint_2 = shoulder_lift, q_urdf = q_planner + 1.25
      joint_3 = elbow_flex,    q_urdf = q_planner + 1.525
      joint_4 = wrist_flex,    q_urdf = q_planner + 0.570795
      joint_5 = wrist_roll,    q_urdf = q_planner + 0
      joint_6 = gripper,       q_urdf = q_planner + 0.875
  with the same axes and signs. The site "tool" sits at the URDF's gripper_tcp, turned half a
  turn about its y axis: gripper_tcp's z axis points from the fingertips back into the
  wrist, the site's z points out of the fingers (the approach axis) and its x away from the
  moving jaw's hinge, as on the SO-101 (y is gripper_tcp's y).
  Collision geometry: capsules and boxes sized to the printed links and Dynamixel servos.
-->
<mujoco model="koch">
  <compiler angle="radian" eulerseq="XYZ" autolimits="true" inertiafromgeom="true"/>
  <default>
    <geom density="1250" rgba="0.9 0.9 0.9 1"/>
    <joint damping="0.1" armature="0.01"/>
    <default class="servo"><geom rgba="0.12 0.12 0.12 1"/></default>
  </default>
  <worldbody>
    <body name="base_link">
      <geom name="base" type="box" pos="0.006 -0.029 0.009" size="0.035 0.035 0.009"/>
      <body name="link_1" pos="0.005766 -0.028665 0.018513">
        <geom name="pan_servo" class="servo" type="box" pos="0 -0.006 0.010" size="0.012 0.018 0.010"/>
        <frame pos="0 -0.011858 0.020066">
          <body name="link_2" axisangle="0 0 -1 0">
            <joint name="shoulder_pan" axis="0 0 -1" range="-3.14159 3.14159"/>
            <geom name="shoulder" class="servo" type="capsule" fromto="0 0 0.004 0.020713 0 0.015368" size="0.016"/>
            <frame pos="0.020713 0 0.015368" euler="1.5707963 0 0">
              <body name="link_3" axisangle="-1 0 0 1.25">
                <joint name="shoulder_lift" axis="-1 0 0" range="-1.25 1.25"/>
                <geom name="upper_arm" type="capsule" fromto="-0.012 0 0 -0.038026 -0.014951 0.108424" size="0.014"/>
                <frame pos="-0.038026 -0.014951 0.108424" euler="-1.5707963 0 0">
                  <body name="link_4" axisangle="1 0 0 1.525">
                    <joint name="elbow_flex" axis="1 0 0" range="-1.525 1.525"/>
                    <geom name="lower_arm" type="capsule" fromto="0 -0.006 0 -0.000251 -0.100502 0.002641" size="0.013"/>
                    <frame pos="-0.000251 -0.100502 0.002641" euler="-1.5707963 0 0">
                      <body name="link_5" axisangle="1 0 0 0.570795">
                        <joint name="wrist_flex" axis="1 0 0" range="-1.570795 1.570795"/>
                        <geom name="wrist" class="servo" type="capsule" fromto="0.006 0 -0.006 0.019234 0.00037 -0.040" size="0.013"/>
                        <frame pos="0.019234 0.00037 -0.044779" euler="0 0 -1.5707963">
                          <body name="link_6" axisangle="0 0 -1 0">
                            <joint name="wrist_roll" axis="0 0 -1" range="-3.14159 3.14159"/>
                            <geom name="gripper_body" class="servo" type="box" pos="0.002 -0.006 -0.018" size="0.017 0.019 0.016"/>
                            <geom name="fixed_jaw" type="capsule" fromto="-0.008 0 -0.036 -0.008 0 -0.060" size="0.005"/>
                            <site name="tool" pos="-0.008 0 -0.065" euler="0 3.141592653589793 0" size="0.004"/>
                            <frame pos="0.007429 -0.017441 -0.013336">
                              <body name="gripper" axisangle="0 -1 0 0.875">
                                <joint name="gripper" axis="0 -1 0" range="-0.875 0.875"/>
                                <geom name="moving_jaw" type="capsule" fromto="0.002 0.017 -0.020 0.002 0.017 -0.050" size="0.005"/>
                              </body>
                            </frame>
                          </body>
                        </frame>
                      </body>
                    </frame>
                  </body>
                </frame>
              </body>
            </frame>
          </body>
        </frame>
      </body>
    </body>
  </worldbody>
</mujoco>
