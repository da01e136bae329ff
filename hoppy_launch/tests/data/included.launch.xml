<?xml version="1.0"?>
<!-- Fixture: included by args.launch.xml; `who` has no default. -->
<launch>
  <arg name="who"/>
  <let name="leaked" value="from-include"/>
  <executable cmd="fake_node included $(var who) $(env HOPPY_TEST_ENV fallback) $(dirname)" output="screen"/>
</launch>
