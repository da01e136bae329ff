<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hoppy_controller_node</name>
  <version>0.1.0</version>
  <description>The HOPPY hopping controller (contact state machine, Bezier stance force, Raibert placement, speed regulation) as a ROS 2 node: /motor_voltage from /joint_states, /contact and /cmd_speed.</description>
  <maintainer email="hoppy@example.invalid">HOPPY ROS 2 maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <depend>hoppy_description</depend>
  <exec_depend>hoppy_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
