<!--
  SO-101 follower arm, written by fiveaxis-planner from the kinematic figures of
  TheRobotStudio/SO-ARM100 Simulation/SO101/so101_new_calib.urdf (Apache-2.0).

  Each body's pos/euler is the URDF joint origin (xyz, rpy) of the joint that moves it, so
  the frames are the URDF link frames; euler uses the URDF convention (fixed axes X, Y, Z).
  Zero of every joint is LeRobot's degree-mode zero (the middle of the calibrated range),
  which is the zero of so101_new_calib.urdf. Joint names are LeRobot's motor names.
  The site "tool" is the URDF's gripper_frame_link: z is the approach axis.
  Collision geometry: capsules and boxes sized to the printed links and STS3215 servos.
-->
<mujoco model="so101">
  <compiler angle="radian" eulerseq="XYZ" autolimits="true" inertiafromgeom="true"/>
  <default>
    <geom density="1250" rgba="0.95 0.75 0.15 1"/>
    <joint damping="0.1" armature="0.01"/>
    <default class="servo"><geom rgba="0.12 0.12 0.12 1"/></default>
  </default>
  <worldbody>
    <body name="base_link">
      <geom name="base" type="box" pos="0.030 0 0.027" size="0.055 0.045 0.027"/>
      <body name="shoulder_link" pos="0.0388353 -8.97657e-09 0.0624" euler="3.14159 4.18253e-17 -3.14159">
        <joint name="shoulder_pan" axis="0 0 1" range="-1.91986 1.91986"/>
        <geom name="shoulder" class="servo" type="capsule" fromto="0 0 0.012 -0.0304 -0.0183 -0.0542" size="0.022"/>
        <body name="upper_arm_link" pos="-0.0303992 -0.0182778 -0.0542" euler="-1.5708 -1.5708 0">
          <joint name="shoulder_lift" axis="0 0 1" range="-1.74533 1.74533"/>
          <geom name="upper_arm" type="capsule" fromto="0 0 0.018 -0.11257 -0.028 0.018" size="0.018"/>
          <body name="lower_arm_link" pos="-0.11257 -0.028 1.73763e-16" euler="-3.63608e-16 8.74301e-16 1.5708">
            <joint name="elbow_flex" axis="0 0 1" range="-1.69 1.69"/>
            <geom name="lower_arm" type="capsule" fromto="0 0 0.018 -0.1349 0.0052 0.018" size="0.016"/>
            <body name="wrist_link" pos="-0.1349 0.0052 3.62355e-17" euler="4.02456e-15 8.67362e-16 -1.5708">
              <joint name="wrist_flex" axis="0 0 1" range="-1.65806 1.65806"/>
              <geom name="wrist" class="servo" type="capsule" fromto="0 -0.012 0.018 0 -0.048 0.018" size="0.017"/>
              <body name="gripper_link" pos="5.55112e-17 -0.0611 0.0181" euler="1.5708 0.0486795 3.14159">
                <joint name="wrist_roll" axis="0 0 1" range="-2.74385 2.84121"/>
                <geom name="gripper_body" class="servo" type="box" pos="0.004 0.002 -0.022" size="0.021 0.019 0.022"/>
                <geom name="fixed_jaw" type="capsule" fromto="-0.0079 -0.0002 -0.050 -0.0079 -0.0002 -0.092" size="0.006"/>
                <site name="tool" pos="-0.0079 -0.000218121 -0.0981274" euler="0 3.14159 0" size="0.004"/>
                <body name="moving_jaw_so101_v1_link" pos="0.0202 0.0188 -0.0234" euler="1.5708 -5.24284e-08 -1.41553e-15">
                  <joint name="gripper" axis="0 0 1" range="-0.174533 1.74533"/>
                  <geom name="moving_jaw" type="capsule" fromto="-0.004 -0.010 0.019 -0.012 -0.068 0.019" size="0.006"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
