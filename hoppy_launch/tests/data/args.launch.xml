<?xml version="1.0"?>
<!-- Fixture: arguments, choices, <let>, scoped groups, includes (not scoped), conditions. -->
<launch>
  <arg name="mode" default="reference" description="fidelity">
    <choice value="reference"/>
    <choice value="physical"/>
  </arg>
  <let name="greeting" value="hi-$(var mode)"/>
  <group>
    <let name="inner" value="set-in-group"/>
  </group>
  <include file="$(dirname)/included.launch.xml">
    <arg name="who" value="$(var greeting)"/>
  </include>
  <executable cmd="fake_node $(var who) $(var leaked) $(var inner not-leaked)" name="ref" output="screen" if="$(equals $(var mode) reference)"/>
  <executable cmd="fake_node physical" name="phys" output="screen" unless="$(equals $(var mode) reference)"/>
  <log message="mode is $(var mode)"/>
</launch>
