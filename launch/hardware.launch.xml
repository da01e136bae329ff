<?xml version="1.0"?>
<!--
  HOPPY on the robot: hoppy_driver_node + the same hoppy_controller_node (+ hoppy record).
      ros2 launch hoppy_description hardware.launch.xml port:=/dev/ttyACM0 speed:=0.8
      hoppy launch hardware port:=/dev/ttyACM0 speed:=0.8
  Without a robot: hoppy launch hardware fake_mcu:=true port:=/tmp/hoppy_mcu
  The arguments are those of hoppy.launch.xml (show them with -s / hoppy launch hardware -s).
-->
<launch>
  <include file="$(find-pkg-share hoppy_description)/launch/hoppy.launch.xml">
    <arg name="source" value="hardware"/>
  </include>
</launch>
