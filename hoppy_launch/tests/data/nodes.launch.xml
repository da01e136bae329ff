<?xml version="1.0"?>
<!-- Fixture: a node with every kind of ROS argument, and one with none. -->
<launch>
  <arg name="speed" default="1.0"/>
  <arg name="robot" default="hoppy"/>
  <set_parameter name="use_sim_time" value="true"/>
  <set_remap from="/cmd" to="/cmd_speed"/>
  <group>
    <push-ros-namespace namespace="$(var robot)"/>
    <node pkg="pkg_a" exec="fake_node" name="sim" namespace="sim_ns" args="--verbose" ros_args="--log-level debug" output="screen">
      <param name="speed" value="$(var speed)" type="float"/>
      <param name="rate" value="1000"/>
      <param name="gains">
        <param name="kp" value="150"/>
        <param name="kd" value="5.0"/>
      </param>
      <param from="$(dirname)/params.yaml"/>
      <remap from="/joint_states" to="/sim/joint_states"/>
      <env name="FAKE_MARK" value="x y"/>
    </node>
  </group>
  <node pkg="pkg_b" exec="fake_node" output="screen">
    <param name="mode" value="physical"/>
  </node>
</launch>
