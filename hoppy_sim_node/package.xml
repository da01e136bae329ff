<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hoppy_sim_node</name>
  <version>0.1.0</version>
  <description>Simulator of the HOPPY hopping robot (hybrid flight/impact/stance dynamics) as a ROS 2 node: /joint_states, /contact, /clock, /tf, /robot_description, /hop_summary, /diagnostics from /motor_voltage.</description>
  <maintainer email="hoppy@example.invalid">HOPPY ROS 2 maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <depend>hoppy_description</depend>
  <exec_depend>hoppy_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
