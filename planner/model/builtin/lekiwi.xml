<!--
  LeKiwi mobile base, written by fiveaxis-planner from LeRobot's LeKiwi driver constants and
  the figures of SIGRobotics-UIUC/LeKiwi URDF/LeKiwi.urdf (Apache-2.0).

  Frame of "lekiwi_base": on the floor under the base centre, x forward, y left, z up. Its
  planar pose (x, y, yaw) in the world is a parameter of the loaded robot, not a joint.
  Three omniwheels (LeRobot names; bus ids 7, 8, 9) at 60, 180 and -60 degrees around the
  centre, 0.125 m out (LeRobot's base radius), 4-inch wheels (0.0508 m radius, so the axles
  are 0.0508 m above the floor); each wheel turns about its radial line, so it drives along
  its mounting angle + 90 degrees. The lower plate (radius 0.108 m) has its frame 0.018 m
  below the axles. The SO-101 arm (planner/model/builtin/so101.xml) is attached at the site
  "arm_mount" with the prefix "arm_", so that its pan axis is 0.067 m forward of the centre
  and its pan joint 0.119 m above the lower plate's frame (0.1518 m above the floor).
-->
<mujoco model="lekiwi">
  <compiler angle="radian" autolimits="true" inertiafromgeom="true"/>
  <default>
    <geom density="800" rgba="0.85 0.85 0.85 1"/>
    <default class="wheel"><geom rgba="0.2 0.2 0.2 1" density="600"/></default>
  </default>
  <worldbody>
    <body name="lekiwi_base">
      <geom name="lower_plate" type="cylinder" pos="0 0 0.0328" size="0.108 0.003"/>
      <geom name="upper_plate" type="cylinder" pos="0 0 0.0858" size="0.108 0.003"/>
      <geom name="battery" type="box" pos="-0.03 0 0.058" size="0.05 0.035 0.022"/>
      <body name="base_left_wheel_link" pos="0.0625 0.10825317547305482 0.0508" euler="0 0 1.0471975511965976">
        <joint name="base_left_wheel" axis="1 0 0"/>
        <geom name="left_wheel" class="wheel" type="cylinder" euler="0 1.5707963267948966 0" size="0.0508 0.0125"/>
      </body>
      <body name="base_back_wheel_link" pos="-0.125 0 0.0508" euler="0 0 3.141592653589793">
        <joint name="base_back_wheel" axis="1 0 0"/>
        <geom name="back_wheel" class="wheel" type="cylinder" euler="0 1.5707963267948966 0" size="0.0508 0.0125"/>
      </body>
      <body name="base_right_wheel_link" pos="0.0625 -0.10825317547305482 0.0508" euler="0 0 -1.0471975511965976">
        <joint name="base_right_wheel" axis="1 0 0"/>
        <geom name="right_wheel" class="wheel" type="cylinder" euler="0 1.5707963267948966 0" size="0.0508 0.0125"/>
      </body>
      <site name="arm_mount" pos="0.0281647 0 0.0894" size="0.005"/>
    </body>
  </worldbody>
</mujoco>
