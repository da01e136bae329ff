<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hoppy_driver_node</name>
  <version>0.1.0</version>
  <description>Serial-protocol driver of the real HOPPY robot's microcontroller as a ROS 2 node: the same /joint_states, /contact and /motor_voltage as the simulator.</description>
  <maintainer email="hoppy@example.invalid">HOPPY ROS 2 maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <depend>hoppy_description</depend>
  <exec_depend>hoppy_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
