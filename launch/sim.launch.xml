<?xml version="1.0"?>
<!--
  HOPPY in simulation: hoppy_sim_node + hoppy_controller_node (+ hoppy record).
      ros2 launch hoppy_description sim.launch.xml speed:=1.2 hops:=20 record:=true bag:=run1
      hoppy launch sim speed:=1.2 hops:=20 record:=true bag:=run1
  The arguments are those of hoppy.launch.xml (show them with -s / hoppy launch sim -s).
-->
<launch>
  <include file="$(find-pkg-share hoppy_description)/launch/hoppy.launch.xml">
    <arg name="source" value="sim"/>
  </include>
</launch>
