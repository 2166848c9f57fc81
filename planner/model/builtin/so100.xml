<!--
  SO-100 arm, written by fiveaxis-planner from the kinematic figures of
  TheRobotStudio/SO-ARM100 Simulation/SO100/so100.urdf (Apache-2.0).

  Each <frame> is the URDF joint origin (xyz, rpy; euler in the URDF's fixed-axis X, Y, Z
  convention) and the body inside it is turned about the joint axis by the middle of the
  URDF's joint range, so a joint angle of zero here is LeRobot's degree-mode zero (the
  middle of the range). The mapping to the reference file is
      q_urdf = q_planner + (lower_urdf + upper_urdf) / 2
  with the same axis and sign; the middles are, in radians: shoulder_pan 0,
  shoulder_lift 1.75, elbow_flex -1.57079, wrist_flex -0.65, wrist_roll 0, gripper 0.9.
  Joint names are the URDF's, which are LeRobot's motor names.

  The reference file has no tool frame. The site "tool" is defined at the jaw centre in the
  SO-101 convention (gripper_frame_link): on the wrist_roll axis side opposite the jaw
  pivot, 7.9 mm off the roll axis, 74.7 mm past the jaw pivot along the roll axis (SO-101:
  pivot 23.4 mm, tool point 98.1 mm along that axis), with z the approach axis (pointing
  out of the fingers, -y of the URDF's gripper link) and x away from the jaw pivot.
  Collision geometry: capsules and boxes sized to the printed links and STS3215 servos.
-->
<mujoco model="so100">
  <compiler angle="radian" eulerseq="XYZ" autolimits="true" inertiafromgeom="true"/>
  <default>
    <geom density="1250" rgba="0.95 0.75 0.15 1"/>
    <joint damping="0.1" armature="0.01"/>
    <default class="servo"><geom rgba="0.12 0.12 0.12 1"/></default>
  </default>
  <worldbody>
    <body name="base">
      <geom name="base" type="box" pos="0 -0.03 0.008" size="0.045 0.05 0.008"/>
      <frame pos="0 -0.0452 0.0165" euler="1.57079 0 0">
        <body name="shoulder" axisangle="0 1 0 0">
          <joint name="shoulder_pan" axis="0 1 0" range="-2 2"/>
          <geom name="shoulder" class="servo" type="capsule" fromto="0 0.012 0 0 0.1025 0.0306" size="0.022"/>
          <frame pos="0 0.1025 0.0306" euler="-1.8 0 0">
            <body name="upper_arm" axisangle="1 0 0 1.75">
              <joint name="shoulder_lift" axis="1 0 0" range="-1.75 1.75"/>
              <geom name="upper_arm" type="capsule" fromto="0 0 0 0 0.11257 0.028" size="0.018"/>
              <frame pos="0 0.11257 0.028" euler="1.57079 0 0">
                <body name="lower_arm" axisangle="1 0 0 -1.57079">
                  <joint name="elbow_flex" axis="1 0 0" range="-1.57079 1.57079"/>
                  <geom name="lower_arm" type="capsule" fromto="0 0 0 0 0.0052 0.1349" size="0.016"/>
                  <frame pos="0 0.0052 0.1349" euler="-1 0 0">
                    <body name="wrist" axisangle="1 0 0 -0.65">
                      <joint name="wrist_flex" axis="1 0 0" range="-1.85 1.85"/>
                      <geom name="wrist" class="servo" type="capsule" fromto="0 -0.012 0 0 -0.048 0" size="0.017"/>
                      <frame pos="0 -0.0601 0" euler="0 1.57079 0">
                        <body name="gripper" axisangle="0 1 0 0">
                          <joint name="wrist_roll" axis="0 1 0" range="-3.14158 3.14158"/>
                          <geom name="gripper_body" class="servo" type="box" pos="-0.004 -0.022 0" size="0.021 0.022 0.019"/>
                          <geom name="fixed_jaw" type="capsule" fromto="0.0079 -0.050 0 0.0079 -0.093 0" size="0.006"/>
                          <site name="tool" pos="0.0079 -0.0991 0" euler="1.5707963267948966 0 0" size="0.004"/>
                          <frame pos="-0.0202 -0.0244 0" euler="0 3.14158 0">
                            <body name="jaw" axisangle="0 0 1 0.9">
                              <joint name="gripper" axis="0 0 1" range="-1.1 1.1"/>
                              <geom name="moving_jaw" type="capsule" fromto="0 -0.010 0 0 -0.068 0" size="0.006"/>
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
  </worldbody>
</mujoco>
